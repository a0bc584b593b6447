// bridgerecon viewer: shows an embedded .glb with three.js, components coloured by
// family (the glTF materials), names on hover, the parse tree as a collapsible outline.
//
// This file is bundled (with three.js) into viewer.bundle.js, which the Rust crate
// embeds with include_str!. Rebuild after editing it or upgrading three:
//
//     npm ci --prefix tests/node && npm run --prefix tests/node build-viewer
//
// The page provides two data blocks:
//   <script type="application/json" id="br-tree">   the tree JSON (or null)
//   <script type="text/plain" id="br-glb">           the .glb, base64
// When ready, window.__bridgerecon = { ready: true, components, families } (tests wait
// on it); on failure window.__bridgerecon = { ready: false, error }.

import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

function decodeBase64(text) {
  const bin = atob(text.trim());
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out.buffer;
}

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  for (const c of children) e.append(c);
  return e;
}

// Tree JSON → nested <details>. Nodes look like ["split", L, R],
// ["similar", child, {...}], ["shape", {...}]; anything else is shown as JSON.
function outline(node, path) {
  if (Array.isArray(node) && typeof node[0] === 'string') {
    const kind = node[0];
    const params = node.slice(1).filter((x) => !Array.isArray(x));
    const kids = node.slice(1).filter((x) => Array.isArray(x));
    let label = kind;
    for (const p of params) {
      if (p && typeof p === 'object' && p.type) label += ' · ' + p.type;
      if (p && typeof p === 'object' && p.family) label += ' · ' + p.family;
    }
    const d = el('details', { open: '', 'data-path': path });
    d.append(el('summary', {}, label));
    for (const p of params) {
      d.append(el('div', { class: 'params' }, JSON.stringify(p)));
    }
    kids.forEach((k, i) => d.append(outline(k, path + '/' + i)));
    return d;
  }
  if (node && typeof node === 'object' && !Array.isArray(node)) {
    const d = el('details', { open: '' });
    d.append(el('summary', {}, 'tree'));
    for (const [k, v] of Object.entries(node)) {
      if (Array.isArray(v) || (v && typeof v === 'object')) {
        const sub = outline(v, path + '/' + k);
        sub.querySelector('summary').prepend(k + ': ');
        d.append(sub);
      } else {
        d.append(el('div', { class: 'params' }, k + ': ' + JSON.stringify(v)));
      }
    }
    return d;
  }
  return el('div', { class: 'params' }, JSON.stringify(node));
}

function main() {
  const state = { ready: false };
  window.__bridgerecon = state;
  const treeText = document.getElementById('br-tree').textContent;
  const glbText = document.getElementById('br-glb').textContent;
  const tree = JSON.parse(treeText);
  const side = document.getElementById('outline');
  if (tree !== null) side.append(outline(tree, ''));

  const view = document.getElementById('view');
  const tip = document.getElementById('tip');
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setSize(view.clientWidth, view.clientHeight);
  view.append(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xeef1f5);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 2.0));
  const sun = new THREE.DirectionalLight(0xffffff, 1.5);
  sun.position.set(1, 2, 1.5);
  scene.add(sun);
  const camera = new THREE.PerspectiveCamera(45, view.clientWidth / view.clientHeight, 0.01, 1e7);
  const controls = new OrbitControls(camera, renderer.domElement);
  const render = () => renderer.render(scene, camera);
  controls.addEventListener('change', render);
  window.addEventListener('resize', () => {
    camera.aspect = view.clientWidth / view.clientHeight;
    camera.updateProjectionMatrix();
    renderer.setSize(view.clientWidth, view.clientHeight);
    render();
  });

  new GLTFLoader().parse(
    decodeBase64(glbText),
    '',
    (gltf) => {
      const root = gltf.scene;
      scene.add(root);
      root.updateMatrixWorld(true);
      const box = new THREE.Box3().setFromObject(root);
      const size = box.getSize(new THREE.Vector3()).length() || 1;
      const centre = box.getCenter(new THREE.Vector3());
      camera.near = size / 1000;
      camera.far = size * 100;
      camera.position.copy(centre).add(new THREE.Vector3(0.6, 0.45, 0.8).multiplyScalar(size));
      camera.updateProjectionMatrix();
      controls.target.copy(centre);
      controls.update();

      const meshes = [];
      const families = new Map();
      // three.js sanitises node names ("/" and "." are dropped); keep the file's.
      const assoc = gltf.parser.associations;
      const jsonNodes = gltf.parser.json.nodes || [];
      root.traverse((o) => {
        if (o.isMesh) {
          const a = assoc.get(o);
          if (a && a.nodes !== undefined && jsonNodes[a.nodes]) o.userData.name = jsonNodes[a.nodes].name;
          meshes.push(o);
          const fam = (o.userData && o.userData.family) || o.material.name || 'component';
          if (!families.has(fam)) families.set(fam, o.material.color ? o.material.color.getHexString() : '888888');
        }
      });
      const legend = document.getElementById('legend');
      for (const [fam, hex] of families) {
        legend.append(el('div', {}, el('span', { class: 'swatch', style: 'background:#' + hex }), fam));
      }
      document.getElementById('count').textContent = meshes.length + ' components';

      const ray = new THREE.Raycaster();
      const ndc = new THREE.Vector2();
      let lit = null;
      let litColor = null;
      renderer.domElement.addEventListener('pointermove', (ev) => {
        const r = renderer.domElement.getBoundingClientRect();
        ndc.set(((ev.clientX - r.left) / r.width) * 2 - 1, -((ev.clientY - r.top) / r.height) * 2 + 1);
        ray.setFromCamera(ndc, camera);
        const hit = ray.intersectObjects(meshes, false)[0];
        if (lit) {
          lit.material = litColor;
          lit = null;
        }
        if (hit) {
          lit = hit.object;
          litColor = lit.material;
          lit.material = litColor.clone();
          lit.material.emissive = new THREE.Color(0x553300);
          const u = lit.userData || {};
          tip.textContent = (u.name || lit.name) + (u.kind ? ' (' + u.kind + ')' : '');
          tip.style.left = ev.clientX + 12 + 'px';
          tip.style.top = ev.clientY + 12 + 'px';
          tip.style.display = 'block';
        } else {
          tip.style.display = 'none';
        }
        render();
      });

      render();
      state.components = meshes.length;
      state.families = [...families.keys()];
      state.ready = true;
    },
    (err) => {
      state.error = String(err && err.message ? err.message : err);
      document.getElementById('count').textContent = 'could not load the model: ' + state.error;
    },
  );
}

try {
  main();
} catch (e) {
  window.__bridgerecon = { ready: false, error: String(e) };
  throw e;
}

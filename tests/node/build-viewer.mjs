// Bundles crates/export/viewer/viewer.js (with three.js from node_modules) into
// crates/export/viewer/viewer.bundle.js, which bridgerecon-export embeds with
// include_str!. Run: npm ci --prefix tests/node && npm run --prefix tests/node build-viewer
import { build } from 'esbuild';
import { fileURLToPath } from 'node:url';
import path from 'node:path';

const here = path.dirname(fileURLToPath(import.meta.url));
const viewer = path.resolve(here, '../../crates/export/viewer');
await build({
  entryPoints: [path.join(viewer, 'viewer.js')],
  outfile: path.join(viewer, 'viewer.bundle.js'),
  bundle: true,
  minify: true,
  format: 'iife',
  target: ['es2020'],
  legalComments: 'inline',
  nodePaths: [path.join(here, 'node_modules')],
  logLevel: 'info',
});

// Renders a viewer page in headless Chromium (SwiftShader WebGL) and measures the
// screenshot. Usage: node screenshot.mjs PAGE.html OUT.png [chromium-path]
// Prints one JSON line {ready, error, components, families, width, height, mean, std}
// (std = standard deviation of the grey level over all pixels, 0..255).
// Exit status 0 when the page reported ready, 1 otherwise.
import { chromium } from 'playwright-core';
import { PNG } from 'pngjs';
import { mkdtemp, rm, writeFile } from 'node:fs/promises';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

const [page, out, exe = process.env.CHROMIUM || '/usr/bin/chromium'] = process.argv.slice(2);
if (!page || !out) {
  console.error('usage: node screenshot.mjs PAGE.html OUT.png [chromium]');
  process.exit(2);
}
const profile = await mkdtemp(path.join(tmpdir(), 'br-chromium-'));
const browser = await chromium.launchPersistentContext(profile, {
  executablePath: exe,
  headless: true,
  viewport: { width: 960, height: 640 },
  args: [
    '--headless', '--no-sandbox', '--disable-gpu', '--enable-unsafe-swiftshader',
    '--use-angle=swiftshader', '--disable-background-networking',
    '--disable-component-update', '--disable-sync',
  ],
});
let result = { ready: false };
try {
  const tab = browser.pages()[0] || (await browser.newPage());
  const logs = [];
  tab.on('console', (m) => logs.push(m.text()));
  tab.on('pageerror', (e) => logs.push(String(e)));
  await tab.goto(pathToFileURL(path.resolve(page)).href);
  await tab
    .waitForFunction(() => window.__bridgerecon && (window.__bridgerecon.ready || window.__bridgerecon.error), null, { timeout: 60000 })
    .catch(() => {});
  const state = await tab.evaluate(() => window.__bridgerecon || {});
  // Hover the centre of the view: the tooltip shows a component name if one is there.
  const box = await tab.locator('#view canvas').boundingBox();
  let hover = null;
  if (box) {
    await tab.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
    hover = await tab.evaluate(() => {
      const t = document.getElementById('tip');
      return t.style.display === 'block' ? t.textContent : null;
    });
  }
  const outline = await tab.evaluate(() => document.querySelectorAll('#outline details').length);
  const png = await tab.locator('#view canvas').screenshot();
  await writeFile(out, png);
  const img = PNG.sync.read(png);
  let sum = 0;
  let sum2 = 0;
  const n = img.width * img.height;
  for (let i = 0; i < n; i++) {
    const g = 0.299 * img.data[4 * i] + 0.587 * img.data[4 * i + 1] + 0.114 * img.data[4 * i + 2];
    sum += g;
    sum2 += g * g;
  }
  const mean = sum / n;
  result = {
    ready: !!state.ready,
    error: state.error || null,
    components: state.components ?? null,
    families: state.families ?? null,
    outline,
    hover,
    width: img.width,
    height: img.height,
    mean,
    std: Math.sqrt(Math.max(0, sum2 / n - mean * mean)),
    logs: logs.slice(0, 20),
  };
} finally {
  await browser.close();
  await rm(profile, { recursive: true, force: true });
}
console.log(JSON.stringify(result));
process.exit(result.ready ? 0 : 1);

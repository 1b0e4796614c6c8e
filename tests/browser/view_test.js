// tests/browser/view_test.js - the `tlbf view` page in a real browser
// (docs/views.md): Debian's chromium, headless, driven by playwright-core,
// opens the page from disk and checks that no console error appears, the
// 3-D canvas is not blank, moving the time slider changes the picture, and a
// muscle switched off in the list vanishes. Run by ctest as browser_view;
// exit 77 (skipped) when playwright-core or chromium is missing.
'use strict';
const fs = require('fs');
const os = require('os');
const path = require('path');
const { execFileSync } = require('child_process');

const root = path.resolve(__dirname, '..', '..');
const exe = process.env.TLBF_EXE || path.join(root, 'build', 'tlbf');
const chromium = process.env.TLBF_CHROMIUM || '/usr/bin/chromium';
let playwright;
try {
  playwright = require(path.join(root, 'node_modules', 'playwright-core'));
} catch (e) {
  console.log('skipped: playwright-core is not installed (npm ci in ' + root + ')');
  process.exit(77);
}
if (!fs.existsSync(chromium)) {
  console.log('skipped: no chromium at ' + chromium + ' (apt-get install chromium)');
  process.exit(77);
}

function fail(msg) {
  console.error('FAIL: ' + msg);
  process.exit(1);
}

// A 1 s motion of the shoulder and a result file of muscle values.
const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'tlbf-view-'));
const rows = [];
for (let k = 0; k <= 20; ++k) {
  const t = k * 0.05;
  rows.push([t.toFixed(3), (0.2 + 0.3 * t).toFixed(4), (0.3 + 1.2 * t).toFixed(4), (-0.4 * t).toFixed(4), (0.5 + t).toFixed(4)].join('\t'));
}
fs.writeFileSync(path.join(dir, 'motion.sto'), 'motion\nversion=1\nnRows=21\nnColumns=5\ninDegrees=no\nendheader\n' +
  'time\telv_angle\tshoulder_elv\tshoulder_rot\telbow_flexion\n' + rows.join('\n') + '\n');
fs.mkdirSync(path.join(dir, 'results'));
const muscles = ['DELT1', 'DELT2', 'DELT3', 'SUPSP', 'INFSP'];
const act = [];
for (let k = 0; k <= 10; ++k)
  act.push([(0.1 * k).toFixed(2)].concat(muscles.map(function (m, i) { return (0.1 + 0.08 * i + 0.05 * k).toFixed(3); })).join('\t'));
fs.writeFileSync(path.join(dir, 'results', 'activation.sto'), 'activation\nversion=1\nnRows=11\nnColumns=6\ninDegrees=no\nendheader\n' +
  'time\t' + muscles.join('\t') + '\n' + act.join('\n') + '\n');
const args = ['view', path.join(root, 'models', 'shoulder_desapio13.json'), '--variant', 'constrained',
  '--motion', path.join(dir, 'motion.sto'), '--results', path.join(dir, 'results'), '--fps', '20',
  '--out', path.join(dir, 'page')];
const bones = path.join(process.env.TLBF_REFERENCE_DATA || path.join(root, '..', 'shared', 'data'),
  'holzbaur2005_upper_limb', 'geometry_stl_from_myo_sim');
if (fs.existsSync(bones)) args.push('--geometry', bones);
console.log(execFileSync(exe, args, { encoding: 'utf8' }).trim());

// Pixels of the 3-D canvas unlike the background, and those of the
// selected-muscle yellow (0xffc800), counted in the page.
function countPixels() {
  const c = document.querySelector('#view canvas');
  const tmp = document.createElement('canvas');
  tmp.width = c.width; tmp.height = c.height;
  const g = tmp.getContext('2d');
  g.drawImage(c, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  let drawn = 0, yellow = 0;
  for (let k = 0; k < d.length; k += 4) {
    if (Math.abs(d[k] - 247) + Math.abs(d[k + 1] - 247) + Math.abs(d[k + 2] - 245) > 24) ++drawn;
    if (d[k] > 200 && d[k + 1] > 140 && d[k + 1] - d[k + 2] > 60) ++yellow; /* yellow, antialiased */
  }
  return { drawn: drawn / (d.length / 4), yellow: yellow, picture: tmp.toDataURL() };
}

(async function () {
  const browser = await playwright.chromium.launch({
    executablePath: chromium,
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'],
  });
  const page = await browser.newPage({
    viewport: process.env.TLBF_VIEW_SCREENSHOT ? { width: 960, height: 600 } : { width: 1200, height: 800 } });
  const errors = [];
  page.on('console', function (m) { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', function (e) { errors.push(String(e)); });
  await page.goto('file://' + path.join(dir, 'page', 'index.html'));
  await page.waitForFunction(function () { return window.tlbfViewer && window.tlbfViewer.ready; }, null, { timeout: 60000 });
  const first = await page.evaluate(countPixels);
  console.log('canvas: ' + (100 * first.drawn).toFixed(1) + '% of the pixels drawn');
  if (!(first.drawn > 0.01)) fail('the canvas is blank');
  await page.locator('#slider').fill('15');
  const moved = await page.evaluate(countPixels);
  if (moved.picture === first.picture) fail('moving the slider to frame 15 did not change the picture');
  console.log('slider: frame 15 differs from frame 0');
  await page.locator('#muscle-list label[data-muscle="DELT1"] span').click();
  const selected = await page.evaluate(countPixels);
  if (process.env.TLBF_VIEW_SCREENSHOT) await page.screenshot({ path: process.env.TLBF_VIEW_SCREENSHOT });
  console.log('DELT1 selected: ' + selected.yellow + ' pixels in its colour');
  if (!(selected.yellow > 20)) fail('the selected muscle DELT1 is not drawn');
  await page.locator('#muscle-list input[data-muscle="DELT1"]').uncheck();
  const hidden = await page.evaluate(countPixels);
  console.log('DELT1 switched off: ' + hidden.yellow + ' pixels in its colour');
  if (hidden.yellow !== 0) fail('DELT1 is still drawn after switching it off');
  const plot = await page.locator('#plot-text').textContent();
  console.log('plot: ' + plot);
  if (!/DELT1/.test(plot)) fail('the plot does not show DELT1');
  await browser.close();
  if (errors.length) fail('console errors: ' + errors.join(' | '));
  fs.rmSync(dir, { recursive: true, force: true });
  console.log('browser_view: passed');
})().catch(function (e) { fail(String(e && e.stack || e)); });

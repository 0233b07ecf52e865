// End-to-end test of the editor in headless chromium (Debian's /usr/bin/chromium, driven by
// playwright-core): start `meshmorph serve` on a free port with no meshes, upload two meshes in the
// page, load a features file, add one more feature pair by clicking on the two canvases, compute,
// move the slider, and check from the page's state and its pixels that the morph changed; then
// download the .glb and the metamesh PLY and check them with the glTF validator and `meshmorph verify`.
//
// Usage: node editor.test.mjs --meshmorph BIN --source S --target T --features F --validator V.js
//                              --out DIR [--screenshot PNG]
import { chromium } from 'playwright-core';
import { spawn, execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';

const args = {};
for (let i = 2; i < process.argv.length; i += 2) args[process.argv[i].replace(/^--/, '')] = process.argv[i + 1];
for (const k of ['meshmorph', 'source', 'target', 'features', 'validator', 'out'])
  if (!args[k]) { console.error(`editor test: missing --${k}`); process.exit(2); }
fs.mkdirSync(args.out, { recursive: true });

let failures = 0;
function check(cond, what) {
  console.log(`${cond ? 'ok  ' : 'FAIL'} ${what}`);
  if (!cond) failures += 1;
}

// The server prints its URL on stdout.
const server = spawn(args.meshmorph, ['serve', '--port', '0'], { stdio: ['ignore', 'pipe', 'pipe'] });
let serverLog = '';
server.stderr.on('data', (d) => { serverLog += d; });
const url = await new Promise((resolve, reject) => {
  let out = '';
  server.stdout.on('data', (d) => {
    out += d;
    const m = out.match(/http:\/\/[^\s]+/);
    if (m) resolve(m[0]);
  });
  server.on('exit', (code) => reject(new Error(`meshmorph serve exited with ${code}: ${serverLog}`)));
  setTimeout(() => reject(new Error('meshmorph serve printed no URL in 10 s')), 10000);
});

const browser = await chromium.launch({ executablePath: process.env.CHROMIUM || '/usr/bin/chromium', headless: true });
try {
  const page = await browser.newPage({ viewport: { width: 1500, height: 800 }, acceptDownloads: true });
  const pageErrors = [];
  page.on('pageerror', (e) => pageErrors.push(e.message));
  page.on('console', (m) => { if (m.type() === 'error') pageErrors.push(m.text()); });
  await page.goto(url);
  await page.waitForFunction(() => window.meshmorph && window.meshmorph.ready, null, { timeout: 20000 });

  // Load two meshes by upload.
  await page.setInputFiles('#upload-source', args.source);
  await page.waitForFunction(() => window.meshmorph.server && window.meshmorph.server.source, null, { timeout: 20000 });
  await page.setInputFiles('#upload-target', args.target);
  await page.waitForFunction(() => window.meshmorph.server && window.meshmorph.server.target && window.meshmorph.server.morphable.ok, null, { timeout: 20000 });
  check(await page.textContent('#morphable') === 'morphable', 'the page says the pair can be morphed');
  const diagnosis = await page.textContent('#diagnosis');
  check(/1 component, genus 0, 0 boundary loops, manifold, orientable/.test(diagnosis), `the diagnosis is shown (${diagnosis.replace(/\n/g, ' | ')})`);

  // Features from a file, then one more pair by clicking: point mode, the source canvas, then the target's.
  await page.setInputFiles('#load-features', args.features);
  const fileFeatures = JSON.parse(fs.readFileSync(args.features, 'utf8'));
  await page.waitForFunction((n) => window.meshmorph.features.points.length === n, fileFeatures.points.length, { timeout: 10000 });
  await page.check('input[name=mode][value=point]');
  await page.click('#view-source canvas', { position: await canvasPoint(page, 'source', 0.5, 0.5) });
  await page.waitForFunction(() => window.meshmorph.pending.source !== null, null, { timeout: 5000 });
  await page.click('#view-target canvas', { position: await canvasPoint(page, 'target', 0.5, 0.5) });
  await page.waitForFunction((n) => window.meshmorph.features.points.length === n, fileFeatures.points.length + 1, { timeout: 10000 });
  const added = await page.evaluate(() => window.meshmorph.features.points.at(-1));
  check(Number.isInteger(added.source) && Number.isInteger(added.target), `a feature pair was added by clicking (${added.source} -> ${added.target})`);
  const onServer = await (await fetch(`${url}api/features`)).json();
  check(onServer.features.points.length === fileFeatures.points.length + 1, 'the server has the new pair');
  // Labels follow the next frame: wait for them rather than count at once (a race that failed once).
  const labelled = await page
    .waitForFunction((n) => document.querySelectorAll('#view-source .labels span.point').length === n, fileFeatures.points.length + 1, { timeout: 5000 })
    .then(() => true, () => false);
  check(labelled, 'every feature point is labelled on the source');
  // Move: select the new point in the list, then click elsewhere on the source in move mode.
  await page.locator('#feature-list li').last().locator('input').focus();
  await page.check('input[name=mode][value=move]');
  await page.click('#view-source canvas', { position: await canvasPoint(page, 'source', 0.56, 0.47) });
  const movedTo = await page
    .waitForFunction((src) => { const p = window.meshmorph.features.points.at(-1); return p.source !== src ? p : null; }, added.source, { timeout: 10000 })
    .then((h) => h.jsonValue(), () => null);
  const movedOnServer = (await (await fetch(`${url}api/features`)).json()).features.points.at(-1);
  check(movedTo && movedTo.target === added.target && movedOnServer.source === movedTo.source,
    `moving the selected point changes its source vertex only (${added.source} -> ${movedTo && movedTo.source}, on the server ${movedOnServer.source})`);
  await page.check('input[name=mode][value=point]');

  // Compute; wait for the preview.
  await page.click('#compute');
  await page.waitForFunction(() => window.meshmorph.job && window.meshmorph.job.state !== 'running', null, { timeout: 180000 });
  const job = await page.evaluate(() => window.meshmorph.job);
  check(job.state === 'done', `the morph job is done (${job.state}${job.error ? ': ' + job.error : ''})`);
  await page.waitForFunction(() => window.meshmorph.morph.loaded, null, { timeout: 30000 });
  check((await page.textContent('#certificate')).startsWith('certificate holds'), 'the page shows that the certificate holds');

  // The slider: t = 0 is the source, the far right end the target.
  const pixels0 = await morphPixels(page);
  const box = await page.locator('#time').boundingBox();
  await page.mouse.click(box.x + box.width - 1, box.y + box.height / 2);
  await page.waitForFunction(() => window.meshmorph.morph.time > 0.99, null, { timeout: 5000 });
  const influences = await page.evaluate(() => window.meshmorph.morph.influences);
  check(Math.abs(influences.reduce((a, b) => a + b, 0) - 1) < 1e-6, `at the end of the slider the morph target weights sum to 1 (${influences})`);
  const pixels1 = await morphPixels(page);
  let changed = 0;
  for (let i = 0; i < pixels0.length; i += 4)
    if (Math.abs(pixels0[i] - pixels1[i]) + Math.abs(pixels0[i + 1] - pixels1[i + 1]) + Math.abs(pixels0[i + 2] - pixels1[i + 2]) > 30) changed += 1;
  const share = changed / (pixels0.length / 4);
  check(share > 0.02, `the morph view changed between t = 0 and t = 1 (${(100 * share).toFixed(1)}% of the pixels)`);
  await page.check('#show-base');
  await page.waitForFunction(() => document.getElementById('message').textContent.startsWith('base domain'), null, { timeout: 10000 });
  if (args.screenshot) await page.screenshot({ path: args.screenshot });

  await page.check('#paths-on-base');
  const onBase = await page.evaluate(() => window.meshmorph.base && window.meshmorph.base.target_paths_on_base.length === window.meshmorph.base.target_paths.length);
  check(onBase, 'the source base edges can be drawn on the target\'s own base domain');
  if (args.screenshot) {
    await page.waitForFunction(() => document.getElementById('message').textContent.startsWith('base domain'), null, { timeout: 10000 });
    await page.screenshot({ path: args.screenshot.replace(/\.png$/, '-target-base.png') });
  }
  await page.uncheck('#paths-on-base');
  await page.check('#wireframe');
  check(await page.evaluate(() => window.meshmorph.inspect.wireframe()), 'the metamesh wireframe toggles on');
  await page.uncheck('#wireframe');

  // Downloads, clicked as a user does: the .glb passes the validator, the metamesh passes
  // `meshmorph verify`, the frames are a tar of OBJ files, the saved features are the server's.
  const glb = path.join(args.out, 'editor.glb'), ply = path.join(args.out, 'editor-metamesh.ply'), feat = path.join(args.out, 'editor-features.json');
  const frames = path.join(args.out, 'editor-frames.tar');
  await download(page, '#dl-glb', glb);
  await download(page, '#dl-ply', ply);
  await download(page, '#save-features', feat);
  await download(page, '#dl-frames', frames);
  const saved = JSON.parse(fs.readFileSync(feat, 'utf8'));
  const serverFeatures = (await (await fetch(`${url}api/features`)).json()).features;
  check(JSON.stringify(saved.points) === JSON.stringify(serverFeatures.points) && saved.points.length === fileFeatures.points.length + 1,
    `Save writes the ${saved.points.length} feature points the server has`);
  const tar = tarEntries(fs.readFileSync(frames));
  check(tar.length === 30 && tar.every((e) => e.name.endsWith('.obj') && e.size > 0), `the frames download is a tar of 30 OBJ frames (${tar.length})`);
  let valid = false;
  try { execFileSync('node', [args.validator, glb], { stdio: 'pipe' }); valid = true; } catch (e) { console.log(String(e.stdout)); }
  check(valid, 'the downloaded .glb has no glTF validator errors or warnings');
  let verified = false;
  try {
    execFileSync(args.meshmorph, ['verify', args.source, args.target, ply, '--features', feat], { stdio: 'pipe' });
    verified = true;
  } catch (e) { console.log(String(e.stdout), String(e.stderr)); }
  check(verified, 'meshmorph verify accepts the downloaded metamesh');

  // Pins: drag the image of a source base vertex (a dot on the target) a few pixels; the map is recomputed.
  await page.check('input[name=mode][value=pin]');
  await page.waitForFunction(() => window.meshmorph.base && window.meshmorph.result && window.meshmorph.result.current, null, { timeout: 30000 });
  const dot = await page.evaluate(() => {
    const s = window.meshmorph, b = s.base, fixed = new Set(s.features.points.map((p) => p.source));
    for (let i = 0; i < b.target_images.length / 3; ++i) {
      if (fixed.has(b.source_base.vertex_ids[i])) continue;
      const p = s.toScreen('target', ...b.target_images.slice(3 * i, 3 * i + 3));
      const box = document.querySelector('#view-target canvas').getBoundingClientRect();
      if (p.visible && p.x > box.left + 40 && p.x < box.right - 40 && p.y > box.top + 40 && p.y < box.bottom - 40) {
        // Only a dot on the visible side: the mesh under the pointer is hit at the dot itself.
        return { i, x: p.x, y: p.y };
      }
    }
    return null;
  });
  check(dot !== null, 'a base vertex image is visible on the target');
  if (dot) {
    const jobBefore = await page.evaluate(() => window.meshmorph.job.id);
    await page.mouse.move(dot.x, dot.y);
    await page.mouse.down();
    await page.mouse.move(dot.x + 3, dot.y + 2, { steps: 3 });
    await page.mouse.up();
    await page.waitForFunction((id) => window.meshmorph.job.id > id && window.meshmorph.job.state !== 'running', jobBefore, { timeout: 120000 });
    const pinned = await page.evaluate(() => ({ pins: window.meshmorph.pins, job: window.meshmorph.job, kind: window.meshmorph.result.kind }));
    check(pinned.pins.length === 1 && pinned.pins[0].base_vertex === dot.i, `the dragged base vertex is pinned (${JSON.stringify(pinned.pins)})`);
    check(pinned.job.state === 'done' && pinned.kind === 'map', `the map was recomputed with the pin (${pinned.job.state} ${pinned.job.error})`);
    const resolve = await page.evaluate(() => window.meshmorph.result.report.correspondence.resolve);
    check(resolve === 'local', `a small drag re-solves the pinned vertex's star only (resolve: ${resolve})`);
    // Save now writes the dragged pin as a file pin: its base vertex's source vertex and the point.
    const withPin = path.join(args.out, 'editor-features-pinned.json');
    await download(page, '#save-features', withPin);
    const filePins = JSON.parse(fs.readFileSync(withPin, 'utf8')).pins || [];
    const pinSource = await page.evaluate((i) => window.meshmorph.base.source_base.vertex_ids[i], dot.i);
    check(filePins.length === 1 && filePins[0].source === pinSource && filePins[0].target_xyz.length === 3, `Save writes the dragged pin (${JSON.stringify(filePins)})`);
  }

  // A feature line: two clicks on each side (the path follows mesh edges), Finish after each side; then delete it.
  await page.check('input[name=mode][value=line]');
  for (const side of ['source', 'target']) {
    await page.click(`#view-${side} canvas`, { position: await canvasPoint(page, side, 0.4, 0.45) });
    await page.click(`#view-${side} canvas`, { position: await canvasPoint(page, side, 0.6, 0.44) });
    await page.waitForFunction((sd) => window.meshmorph.pendingLine[sd].length >= 2, side, { timeout: 10000 }).catch(async (e) => {
      console.log(JSON.stringify(await page.evaluate(() => ({ p: window.meshmorph.pendingLine, e: window.meshmorph.errors, m: document.getElementById("message").textContent }))));
      throw e;
    });
    await page.click('#finish-line');
  }
  await page.waitForFunction(() => window.meshmorph.features.lines.length === 1, null, { timeout: 10000 });
  const line = await page.evaluate(() => window.meshmorph.features.lines[0]);
  check(line.source.length >= 2 && line.target.length >= 2, `a feature line was drawn (${line.source.length} and ${line.target.length} vertices)`);
  const withLine = await (await fetch(`${url}api/features`)).json();
  check(withLine.features.lines.length === 1, 'the server has the line');
  // Move the line's target side: select it, mode move, draw that side again, Finish.
  await page.locator('#feature-list li').last().locator('input').focus();
  await page.check('input[name=mode][value=move]');
  await page.click('#view-target canvas', { position: await canvasPoint(page, 'target', 0.45, 0.55) });
  await page.click('#view-target canvas', { position: await canvasPoint(page, 'target', 0.55, 0.56) });
  await page.waitForFunction(() => window.meshmorph.redraw && window.meshmorph.redraw.path.length >= 2, null, { timeout: 10000 });
  const redrawn = await page.evaluate(() => window.meshmorph.redraw.path.slice());
  await page.click('#finish-line');
  await page.waitForFunction((p) => JSON.stringify(window.meshmorph.features.lines[0].target) === JSON.stringify(p), redrawn, { timeout: 10000 });
  const movedLine = (await (await fetch(`${url}api/features`)).json()).features.lines[0];
  check(JSON.stringify(movedLine.target) === JSON.stringify(redrawn) && JSON.stringify(movedLine.source) === JSON.stringify(line.source),
    `redrawing the selected line's target side replaces it on the server (${line.target.length} -> ${movedLine.target.length} vertices), its source side kept`);
  await page.locator('#feature-list li').last().locator('button').click();
  await page.waitForFunction(() => window.meshmorph.features.lines.length === 0, null, { timeout: 10000 });
  check((await (await fetch(`${url}api/features`)).json()).features.lines.length === 0, 'deleting the line in the list deletes it on the server');

  // Join points: the server joins the feature points by lines (a path through them all), the list
  // shows them; then they are deleted again.
  const points = await page.evaluate(() => window.meshmorph.features.points.length);
  await page.click('#join-points');
  await page.waitForFunction((n) => window.meshmorph.features.lines.length === n - 1, points, { timeout: 10000 });
  const joinedLines = (await (await fetch(`${url}api/features`)).json()).features.lines;
  check(joinedLines.length === points - 1 && joinedLines.every((l) => l.source.length >= 2 && l.target.length >= 2),
    `Join points joins the ${points} feature points by ${joinedLines.length} lines on the server`);
  for (let i = 0; i < points - 1; ++i) {
    const left = await page.evaluate(() => window.meshmorph.features.lines.length);
    await page.locator('#feature-list li').last().locator('button').click();
    await page.waitForFunction((n) => window.meshmorph.features.lines.length === n - 1, left, { timeout: 10000 });
  }
  check((await (await fetch(`${url}api/features`)).json()).features.lines.length === 0, 'the joined lines deleted in the list are deleted on the server');


  // Spatial control: paint a region of the source with the brush, compute with the cosine schedule, play.
  await page.check('input[name=mode][value=paint]');
  const a = await canvasPoint(page, 'source', 0.45, 0.45), sbox = await page.locator('#view-source canvas').boundingBox();
  await page.mouse.move(sbox.x + a.x, sbox.y + a.y);
  await page.mouse.down();
  await page.mouse.move(sbox.x + a.x + 40, sbox.y + a.y + 10, { steps: 5 });
  await page.mouse.up();
  const painted = await page.evaluate(() => window.meshmorph.paint.size);
  check(painted > 0, `the brush painted ${painted} source vertices`);
  await page.selectOption('#schedule', 'cosine');
  const before = await page.evaluate(() => window.meshmorph.result.job);
  await page.click('#compute');
  await page.waitForFunction((id) => window.meshmorph.result && window.meshmorph.result.job > id && window.meshmorph.morph.job === window.meshmorph.result.job, before, { timeout: 120000 });
  const spatial = await page.evaluate(() => ({ report: window.meshmorph.result.report, n: window.meshmorph.morph.influences.length }));
  check(spatial.report.spatial === true && spatial.report.schedule === 'cosine' && spatial.report.certificate.holds, 'the painted, cosine morph is computed and certified');
  check(spatial.n === 16, `a spatial morph plays as keyframe targets (${spatial.n})`);
  const glb2 = path.join(args.out, 'editor-spatial.glb');
  fs.writeFileSync(glb2, Buffer.from(await (await fetch(`${url}api/result/morph.glb`)).arrayBuffer()));
  let valid2 = false;
  try { execFileSync('node', [args.validator, glb2], { stdio: 'pipe' }); valid2 = true; } catch (e) { console.log(String(e.stdout)); }
  check(valid2, 'the spatial .glb has no validator errors or warnings');
  await page.click('#play');
  await page.waitForFunction(() => window.meshmorph.morph.time >= 1, null, { timeout: 20000 });
  check(await page.textContent('#play') === 'Play', 'Play runs the animation to its end and stops');

  // Cameras: linked, an orbit of one view turns the other; unlinked, it does not.
  const drag = async (side) => {
    const b = await page.locator(`#view-${side} canvas`).boundingBox();
    await page.mouse.move(b.x + b.width / 2, b.y + b.height / 2);
    await page.mouse.down();
    await page.mouse.move(b.x + b.width / 2 + 60, b.y + b.height / 2, { steps: 4 });
    await page.mouse.up();
  };
  await page.check('input[name=mode][value=view]');
  const cam = () => page.evaluate(() => ({ s: window.meshmorph.inspect.camera('source'), t: window.meshmorph.inspect.camera('target') }));
  const moved = (a, b) => a.some((x, i) => Math.abs(x - b[i]) > 1e-6);
  let c0 = await cam();
  await drag('source');
  let c1 = await cam();
  check(moved(c0.s, c1.s) && moved(c0.t, c1.t), 'linked cameras: orbiting the source turns the target too');
  await page.uncheck('#link-cameras');
  c0 = await cam();
  await drag('source');
  c1 = await cam();
  check(moved(c0.s, c1.s) && !moved(c0.t, c1.t), 'independent cameras: orbiting the source leaves the target');
  await page.check('#link-cameras');

  // Cancel: a compute stopped at once ends "cancelled", and the server takes the next request.
  // (A larger source, armadillo, makes a job of seconds: a page and a server on two cores cannot
  // promise to cancel a 0.3 s one in time. Cancel is clicked the moment it is enabled.)
  await page.setInputFiles('#upload-source', path.join(path.dirname(args.source), 'armadillo.off'));
  await page.waitForFunction(() => window.meshmorph.server && window.meshmorph.server.source && window.meshmorph.server.source.name === 'armadillo.off' &&
    window.meshmorph.server.morphable.ok, null, { timeout: 30000 });
  await page.evaluate(() => {
    const cancel = document.getElementById('cancel');
    new MutationObserver((_, obs) => { if (!cancel.disabled) { obs.disconnect(); cancel.click(); } }).observe(cancel, { attributes: true });
  });
  const lastJob = await page.evaluate(() => window.meshmorph.job.id);
  await page.click('#compute');
  await page.waitForFunction((id) => window.meshmorph.job && window.meshmorph.job.id > id && window.meshmorph.job.state !== 'running', lastJob, { timeout: 60000 });
  const cancelled = await page.evaluate(() => window.meshmorph.job.state);
  check(cancelled === 'cancelled', `Cancel stops the compute (${cancelled})`);
  check((await fetch(`${url}api/state`)).ok, 'the server answers after a cancel');

  check(pageErrors.length === 0, `no errors in the page (${pageErrors.join(' | ')})`);
} finally {
  await browser.close();
  server.kill('SIGINT');
}
const code = await new Promise((resolve) => server.on('exit', (c, sig) => resolve(c ?? sig)));
check(code === 0, `meshmorph serve stopped cleanly on SIGINT (${code})`);
if (failures) console.log(serverLog);
process.exit(failures ? 1 : 0);

// Clicks a download link or button and saves what the browser downloads.
async function download(page, selector, file) {
  const [dl] = await Promise.all([page.waitForEvent('download', { timeout: 60000 }), page.click(selector)]);
  await dl.saveAs(file);
}

// The entries (name, size) of a ustar archive.
function tarEntries(buf) {
  const out = [];
  for (let at = 0; at + 512 <= buf.length;) {
    const name = buf.toString('utf8', at, at + 100).replace(/\0.*$/s, '');
    if (!name) break;
    if (buf.toString('utf8', at + 257, at + 262) !== 'ustar') break;
    const size = parseInt(buf.toString('utf8', at + 124, at + 136).replace(/\0.*$/s, '').trim(), 8);
    out.push({ name, size });
    at += 512 + Math.ceil(size / 512) * 512;
  }
  return out;
}

// A point on a view's canvas, as a share of its size.
async function canvasPoint(page, view, fx, fy) {
  const b = await page.locator(`#view-${view} canvas`).boundingBox();
  return { x: Math.round(b.width * fx), y: Math.round(b.height * fy) };
}

// The morph view's pixels (RGBA), read back from its canvas after a render.
async function morphPixels(page) {
  return page.evaluate(async () => {
    await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
    const src = document.querySelector('#view-morph canvas');
    const c = document.createElement('canvas');
    c.width = src.width;
    c.height = src.height;
    const ctx = c.getContext('2d');
    ctx.drawImage(src, 0, 0);
    return Array.from(ctx.getImageData(0, 0, c.width, c.height).data);
  });
}

// End-to-end tests of the web viewer: a real semmapd fed by a replayed synthetic sequence,
// the viewer in Debian's Chromium (headless, WebGL through SwiftShader), and assertions on what
// the page draws (window.semmapViewer) against what the API answers.
//
// Run by CTest (web/CMakeLists.txt), or: SEMMAP_BUILD_DIR=build node --test web/test/
// Exits 77 (CTest: skipped) with the reason when Chromium, playwright-core or the build is
// missing.
import assert from 'node:assert/strict';
import { after, before, describe, it } from 'node:test';

import * as h from './harness.mjs';

const FIRST_FRAMES = 8;
const ALL_FRAMES = 14;
const TIMEOUT_MS = 60000;

const t = h.tools();
const why = await h.missing(t);
if (why) {
  console.log(`SKIP: the browser tests need ${why}`);
  process.exit(77);
}

describe('the web viewer', { timeout: 10 * TIMEOUT_MS }, () => {
  let dataDir;
  let sequence;
  let server;
  let session;
  let browser;
  let page;

  const api = (path) => h.getJson(`${server.url}/v1/sessions/${session}${path}`);
  const viewer = (f, arg) => page.evaluate(f, arg);
  // The page has drawn the cells of frame `sequence` (or later) and has nothing pending.
  const drawn = (sequence) => page.waitForFunction(
      (s) => window.semmapViewer.state === 'ready' && window.semmapViewer.sequence >= s &&
             window.semmapViewer.idle(),
      sequence, { timeout: TIMEOUT_MS });
  // Pixels of the canvas close to magenta (the oven's #ff00ff under any light): no other
  // class of the scene has red and blue alike without green.
  const magentaPixels = () => viewer(() => {
    const canvas = document.querySelector('#view');
    const copy = document.createElement('canvas');
    copy.width = canvas.width;
    copy.height = canvas.height;
    const ctx = copy.getContext('2d');
    ctx.drawImage(canvas, 0, 0);
    const { data } = ctx.getImageData(0, 0, copy.width, copy.height);
    let n = 0;
    for (let i = 0; i < data.length; i += 4) {
      const [r, g, b] = [data[i], data[i + 1], data[i + 2]];
      if (r > 90 && b > 90 && Math.abs(r - b) < 30 && g < 0.4 * r) ++n;
    }
    return n;
  });
  const apiVoxels = async () => Object.fromEntries(
      (await api('')).classes.filter((c) => c.voxels > 0).map((c) => [c.name, c.voxels]));
  const apiColours = async () => Object.fromEntries(
      (await api('')).classes.filter((c) => c.voxels > 0).map((c) => [c.name, c.colour]));

  before(async () => {
    dataDir = h.tempDir('semmap-viewer-test');
    sequence = h.syntheticSequence(t, ALL_FRAMES);
    server = await h.startServer(t, dataDir);
    session = await h.createSession(server.url, 'viewer-test');
    await h.setGrid(t, server.url, session, sequence);
    await h.replay(t, server.url, session, sequence, { limit: FIRST_FRAMES });
    browser = await h.launchBrowser(t);
    page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
    page.on('pageerror', (e) => console.log(`page error: ${e.message}`));
    await page.goto(`${server.url}/?session=${session}`);
    await drawn(FIRST_FRAMES);
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
    if (dataDir) h.removeDir(dataDir);
    if (sequence) h.removeDir(sequence);
  });

  it('draws as many voxels of each class as the API counts, one draw call per class', async () => {
    const expected = await apiVoxels();
    assert.ok(Object.keys(expected).length >= 5, `too few classes: ${JSON.stringify(expected)}`);
    assert.deepEqual(await viewer(() => window.semmapViewer.counts()), expected);
    assert.deepEqual(await viewer(() => window.semmapViewer.colours()), await apiColours());
    assert.equal(await viewer(() => window.semmapViewer.voxelLayers()),
                 Object.keys(expected).length);
    // The legend says the same.
    for (const [name, n] of Object.entries(expected)) {
      const row = page.locator(`#legend tr[data-class="${name}"]`);
      assert.equal(await row.locator('.voxels').textContent(), String(n));
    }
    const objects = (await api('/objects')).objects;
    assert.equal(await page.locator('#objects tbody tr').count(), objects.length);
  });

  it('hides exactly the voxels of a class clicked in the legend, and shows them again', async () => {
    const counts = await viewer(() => window.semmapViewer.counts());
    const layersBefore = await viewer(() => window.semmapViewer.voxelLayers());
    const callsBefore = await viewer(() => window.semmapViewer.drawCalls());
    const magentaBefore = await magentaPixels();
    assert.ok(magentaBefore > 500, `the oven covers only ${magentaBefore} pixels`);
    const row = page.locator('#legend tr[data-class="oven"]');
    await row.click();
    await page.waitForFunction(() => window.semmapViewer.visible().oven === false);
    // Wait for the render after the click.
    await page.waitForFunction((n) => window.semmapViewer.drawCalls() === n - 1, callsBefore);
    assert.equal(await magentaPixels(), 0);
    const visible = await viewer(() => window.semmapViewer.visible());
    for (const name of Object.keys(counts)) assert.equal(visible[name], name !== 'oven', name);
    assert.equal(await viewer(() => window.semmapViewer.voxelLayers()), layersBefore - 1);
    assert.match(await row.getAttribute('class'), /hidden/);
    // Counts do not change; only what is drawn does.
    assert.deepEqual(await viewer(() => window.semmapViewer.counts()), counts);
    await row.click();
    await page.waitForFunction(() => window.semmapViewer.visible().oven === true);
    await page.waitForFunction((n) => window.semmapViewer.drawCalls() === n, callsBefore);
    assert.equal(await viewer(() => window.semmapViewer.voxelLayers()), layersBefore);
    assert.equal(await magentaPixels(), magentaBefore);
  });

  it('answers the nearest query from the robot and from a clicked point as the API does', async () => {
    await page.selectOption('#nearest-class', 'oven');
    await page.check('input[name=start][value=robot]');
    await page.click('#nearest-go');
    await page.waitForFunction(() => window.semmapViewer.lastNearest?.class === 'oven');
    const fromRobot = await api('/nearest?class=oven');
    const shown = await viewer(() => window.semmapViewer.lastNearest);
    assert.equal(shown.object, fromRobot.object.id);
    assert.equal(shown.distance_m, fromRobot.distance_m);
    assert.ok(shown.goal, 'no goal pose drawn');
    const text = await page.locator('#nearest-result').textContent();
    assert.ok(text.includes(`oven #${fromRobot.object.id} at ${fromRobot.distance_m.toFixed(2)} m`),
              text);
    assert.match(await page.locator(`#objects tr[data-object="${fromRobot.object.id}"]`)
        .getAttribute('class'), /nearest/);

    // A bottle from a point clicked on the floor: the scene has two, so the start matters.
    const box = await page.locator('#view').boundingBox();
    await page.mouse.click(box.x + box.width * 0.8, box.y + box.height * 0.85);
    const start = (await page.locator('#start-point').textContent()).replace(/[()]/g, '');
    assert.match(start, /^-?\d+\.\d\d, -?\d+\.\d\d, -?\d+\.\d\d$/);
    await page.selectOption('#nearest-class', 'bottle');
    await page.click('#nearest-go');
    await page.waitForFunction(() => window.semmapViewer.lastNearest?.class === 'bottle');
    const fromPoint = await viewer(() => window.semmapViewer.lastNearest);
    const expected = await api(`/nearest?class=bottle&from=${fromPoint.from.join(',')}`);
    assert.equal(fromPoint.object, expected.object.id);
    assert.equal(fromPoint.distance_m, expected.distance_m);
  });

  it('shows frames posted while it is open without a reload', async () => {
    await viewer(() => {
      window.notReloaded = true;
    });
    const framesBefore = await viewer(() => window.semmapViewer.frames);
    assert.equal(framesBefore, FIRST_FRAMES);
    const trajectoryBefore = await viewer(() => window.semmapViewer.poses());
    // The rest of the sequence, from another process, while the page is open.
    await h.replay(t, server.url, session, sequence, { resume: true });
    await drawn(ALL_FRAMES);
    await page.waitForFunction((n) => window.semmapViewer.frames === n, ALL_FRAMES);
    assert.equal(await viewer(() => window.notReloaded), true);
    assert.deepEqual(await viewer(() => window.semmapViewer.counts()), await apiVoxels());
    assert.equal(await page.locator('#frames').textContent(), String(ALL_FRAMES));
    assert.equal(await viewer(() => window.semmapViewer.poses()),
                 trajectoryBefore + ALL_FRAMES - FIRST_FRAMES);
    const objects = (await api('/objects')).objects;
    await page.waitForFunction((n) => window.semmapViewer.objects === n, objects.length);
  });

  it('draws a session that was empty when it opened, in the API\'s colours', async () => {
    const fresh = await h.createSession(server.url, 'viewer-live');
    const live = await browser.newPage({ viewport: { width: 1280, height: 800 } });
    try {
      await live.goto(`${server.url}/?session=${fresh}`);
      await live.waitForFunction(() => window.semmapViewer.state === 'ready');
      assert.deepEqual(await live.evaluate(() => window.semmapViewer.counts()), {});
      await h.replay(t, server.url, fresh, sequence, { limit: 3 });
      await live.waitForFunction(() => window.semmapViewer.sequence >= 3 &&
                                       window.semmapViewer.idle(), null, { timeout: TIMEOUT_MS });
      const details = await h.getJson(`${server.url}/v1/sessions/${fresh}`);
      const classes = details.classes.filter((c) => c.voxels > 0);
      assert.deepEqual(await live.evaluate(() => window.semmapViewer.counts()),
                       Object.fromEntries(classes.map((c) => [c.name, c.voxels])));
      // The events name classes only; their colours come from the session's details.
      await live.waitForFunction((n) => Object.values(window.semmapViewer.colours())
          .filter((c) => c !== '#999999').length === n, classes.length);
      assert.deepEqual(await live.evaluate(() => window.semmapViewer.colours()),
                       Object.fromEntries(classes.map((c) => [c.name, c.colour])));
    } finally {
      await live.close();
    }
  });
});

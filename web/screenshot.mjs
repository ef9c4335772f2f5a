// Takes the README's screenshots of the viewer: a real semmapd, the synthetic demo sequence
// replayed with its floor plan, then a nearest-oven query from the robot or, given a PHRASE,
// two regions (kitchen, living room) and the phrase typed into the ask box, in headless Chromium.
// Usage: SEMMAP_BUILD_DIR=build node web/screenshot.mjs [OUT.png] [FRAMES] [PHRASE]
import { resolve } from 'node:path';

import * as h from './test/harness.mjs';

const out = resolve(process.argv[2] ?? 'docs/viewer.png');
const frames = Number(process.argv[3] ?? 24);
const phrase = process.argv[4];
// The demo room's regions (src/sim demoScene(): the oven, tv and suitcase in the kitchen).
const REGIONS = [
  { name: 'kitchen', polygon: [[-2.5, 1.2], [0.2, 1.2], [0.2, 2.5], [-2.5, 2.5]] },
  { name: 'living room', polygon: [[-2.5, -2.5], [2.5, -2.5], [2.5, -0.3], [-2.5, -0.3]] },
];
const t = h.tools();
const why = await h.missing(t);
if (why) {
  console.error(`screenshot: needs ${why}`);
  process.exit(1);
}

const dataDir = h.tempDir('semmap-screenshot');
const sequence = h.syntheticSequence(t, frames);
const server = await h.startServer(t, dataDir);
let browser;
try {
  const session = await h.createSession(server.url, 'synthetic demo');
  await h.setGrid(t, server.url, session, sequence);
  browser = await h.launchBrowser(t);
  const page = await browser.newPage({ viewport: { width: 1400, height: 860 } });
  await page.goto(`${server.url}/?session=${session}`);
  await page.waitForFunction(() => window.semmapViewer.state === 'ready');
  // Replayed while the page is open: it shows the frames arriving and their rate.
  await h.replay(t, server.url, session, sequence);
  await page.waitForFunction((n) => window.semmapViewer.sequence >= n, frames);
  await page.waitForFunction(() => window.semmapViewer.state === 'ready');
  if (phrase) {
    const put = await h.requestJson('PUT', `${server.url}/v1/sessions/${session}/regions`,
                                    { regions: REGIONS });
    if (put.status !== 200) throw new Error(`PUT regions: ${put.status}`);
    await page.waitForFunction((n) => window.semmapViewer.regions().length === n, REGIONS.length);
    await page.fill('#ask-phrase', phrase);
    await page.press('#ask-phrase', 'Enter');
    await page.waitForFunction((p) => window.semmapViewer.lastAsk?.phrase === p &&
                               window.semmapViewer.lastAsk.state !== 'pending', phrase);
  } else {
    await page.selectOption('#nearest-class', 'oven');
    await page.click('#nearest-go');
    await page.waitForFunction(() => window.semmapViewer.lastNearest?.class === 'oven');
  }
  await page.waitForFunction(() => window.semmapViewer.idle());
  await page.screenshot({ path: out });
  const counts = await page.evaluate(() => window.semmapViewer.counts());
  const total = Object.values(counts).reduce((a, b) => a + b, 0);
  const rate = await page.evaluate(() => window.semmapViewer.rate);
  console.log(`screenshot: ${out} (${frames} frames, ${total} voxels drawn, ` +
              `${rate.toFixed(1)} frames/s shown)`);
} finally {
  await browser?.close();
  await server.stop();
  h.removeDir(dataDir);
  h.removeDir(sequence);
}

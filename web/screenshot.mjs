// Takes the README's screenshot of the viewer: a real semmapd, the synthetic demo sequence
// replayed with its floor plan, a nearest-oven query from the robot, in headless Chromium.
// Usage: SEMMAP_BUILD_DIR=build node web/screenshot.mjs [OUT.png] [FRAMES]
import { resolve } from 'node:path';

import * as h from './test/harness.mjs';

const out = resolve(process.argv[2] ?? 'docs/viewer.png');
const frames = Number(process.argv[3] ?? 24);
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
  await page.selectOption('#nearest-class', 'oven');
  await page.click('#nearest-go');
  await page.waitForFunction(() => window.semmapViewer.lastNearest?.class === 'oven');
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

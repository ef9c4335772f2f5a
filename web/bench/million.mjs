// The viewer on a big map: a real semmapd with a synthetic map of N cells (semmap-data bigmap)
// imported into a session, its voxel pages fetched, then the viewer opened in headless Chromium.
// Prints the times of each step, the bytes, the instances drawn and the draw calls.
// Usage: SEMMAP_BUILD_DIR=build node web/bench/million.mjs [CELLS]
import { spawnSync } from 'node:child_process';
import { join } from 'node:path';

import * as h from '../test/harness.mjs';

const cells = Number(process.argv[2] ?? 1000000);
const t = h.tools();
const why = await h.missing(t);
if (why) {
  console.error(`million: needs ${why}`);
  process.exit(1);
}
const ms = (since) => (performance.now() - since).toFixed(0);

const dataDir = h.tempDir('semmap-million');
const tree = join(dataDir, 'big.ot');
const made = spawnSync(t.semmapData, ['bigmap', '--out', tree, '--cells', String(cells)],
                       { encoding: 'utf8' });
if (made.status !== 0) throw new Error(made.stderr);
const server = await h.startServer(t, dataDir);
let browser;
try {
  const session = await h.createSession(server.url, 'million');
  let start = performance.now();
  await h.importMap(t, server.url, session, tree);
  console.log(`import of ${cells} cells: ${ms(start)} ms`);

  start = performance.now();
  let bytes = 0;
  let pages = 0;
  let after = null;
  do {
    const res = await fetch(`${server.url}/v1/sessions/${session}/map?format=voxels` +
                            (after === null ? '' : `&after=${after}`));
    const body = await res.arrayBuffer();
    bytes += body.byteLength;
    ++pages;
    const view = new DataView(body);
    const header = JSON.parse(new TextDecoder().decode(
        new Uint8Array(body, 12, view.getUint32(8, true))));
    after = header.next;
  } while (after !== null);
  console.log(`voxel pages from node: ${pages} pages, ${(bytes / 1e6).toFixed(1)} MB in ${ms(start)} ms`);

  browser = await h.launchBrowser(t);
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  start = performance.now();
  await page.goto(`${server.url}/?session=${session}`);
  await page.waitForFunction(() => window.semmapViewer.state === 'ready' &&
                                   window.semmapViewer.idle(), null, { timeout: 600000 });
  console.log(`viewer: navigation to first drawn map ${ms(start)} ms`);
  const load = await page.evaluate(() => window.semmapViewer.lastLoad);
  console.log(`viewer: map download ${load.pages} pages, ${load.cells} cells in ` +
              `${load.ms.toFixed(0)} ms (requests, decoding, instance buffers)`);
  const drawn = await page.evaluate(() => window.semmapViewer.counts());
  const total = Object.values(drawn).reduce((a, b) => a + b, 0);
  const calls = await page.evaluate(() => window.semmapViewer.drawCalls());
  const layers = await page.evaluate(() => window.semmapViewer.voxelLayers());
  console.log(`viewer: ${total} instances drawn in ${layers} voxel draw calls ` +
              `(${calls} draw calls in all)`);
  const renderMs = await page.evaluate(() => window.semmapViewer.renderMs(3));
  console.log(`viewer: ${renderMs.toFixed(0)} ms per render (mean of 3, read back; ` +
              'software WebGL, SwiftShader, when there is no GPU)');
  if (total !== cells) throw new Error(`drew ${total} of ${cells} cells`);
} finally {
  await browser?.close();
  await server.stop();
  h.removeDir(dataDir);
}

// The viewer's regions and ask box, end to end: a real semmapd fed a replayed synthetic sequence,
// regions put by the API, phrases typed into the ask box in Debian's Chromium (headless), and
// what the page draws (window.semmapViewer) checked against what the API answers.
//
// Run by CTest (tests/CMakeLists.txt, web.ask), or: SEMMAP_BUILD_DIR=build node --test web/test/
// Exits 77 (CTest: skipped) with the reason when Chromium, playwright-core or the build is
// missing.
import assert from 'node:assert/strict';
import { after, before, describe, it } from 'node:test';

import * as h from './harness.mjs';

const FIRST_FRAMES = 8;
const ALL_FRAMES = 14;
const TIMEOUT_MS = 60000;
const EPS = 1e-5;  // outlines are float32 on the GPU side

// Regions of the synthetic demo room (src/sim demoScene(): the oven at (-0.8, 1.95), the tv at
// (0, 2.3), the suitcase at (-1.7, 1.6)), names written as a person would.
const KITCHEN = { name: 'Kitchen', polygon: [[-2.5, 1.2], [0.2, 1.2], [0.2, 2.5], [-2.5, 2.5]] };
const LIVING = { name: 'Living  Room', polygon: [[-2.5, -2.5], [2.5, -2.5], [2.5, -0.3],
                                                  [-2.5, -0.3]],
                 floor_z_m: 0.1, ceiling_z_m: 2.4 };

const t = h.tools();
const why = await h.missing(t);
if (why) {
  console.log(`SKIP: the browser tests need ${why}`);
  process.exit(77);
}

describe('the viewer\'s regions and ask box', { timeout: 10 * TIMEOUT_MS }, () => {
  let dataDir;
  let sequence;
  let server;
  let session;
  let browser;
  let page;

  const base = () => `${server.url}/v1/sessions/${session}`;
  const api = (path) => h.getJson(`${base()}${path}`);
  const viewer = (f, arg) => page.evaluate(f, arg);
  const putRegions = async (regions) => {
    const r = await h.requestJson('PUT', `${base()}/regions`, { regions });
    assert.equal(r.status, 200, JSON.stringify(r.body));
    return r.body.regions;
  };
  // Types the phrase into the ask box, submits it with Enter and waits for its answer.
  const ask = async (phrase) => {
    await page.fill('#ask-phrase', phrase);
    await page.press('#ask-phrase', 'Enter');
    await page.waitForFunction(
        (p) => window.semmapViewer.lastAsk?.phrase === p &&
               window.semmapViewer.lastAsk.state !== 'pending', phrase, { timeout: TIMEOUT_MS });
    return viewer(() => window.semmapViewer.lastAsk);
  };
  const query = (phrase) => api(`/query?q=${encodeURIComponent(phrase)}`);
  const idsOf = (answer) => answer.objects.map((r) => r.object.id).sort((a, b) => a - b);

  before(async () => {
    dataDir = h.tempDir('semmap-ask-test');
    sequence = h.syntheticSequence(t, ALL_FRAMES);
    server = await h.startServer(t, dataDir);
    session = await h.createSession(server.url, 'ask-test');
    await h.setGrid(t, server.url, session, sequence);
    await h.replay(t, server.url, session, sequence, { limit: FIRST_FRAMES });
    browser = await h.launchBrowser(t);
    page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
    page.on('pageerror', (e) => console.log(`page error: ${e.message}`));
    // One region before the page opens: it comes with the session's details.
    await putRegions([KITCHEN]);
    await page.goto(`${server.url}/?session=${session}`);
    await page.waitForFunction(
        (s) => window.semmapViewer.state === 'ready' && window.semmapViewer.sequence >= s,
        FIRST_FRAMES, { timeout: TIMEOUT_MS });
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
    if (dataDir) h.removeDir(dataDir);
    if (sequence) h.removeDir(sequence);
  });

  it('draws the session\'s regions on their floors, and the regions put while it is open', async () => {
    assert.deepEqual(await viewer(() => window.semmapViewer.regions()), ['kitchen']);
    // Two regions while the page is open: drawn from the session's "regions" event, without a
    // reload, with the names the API made canonical.
    await viewer(() => {
      window.notReloaded = true;
    });
    const stored = await putRegions([KITCHEN, LIVING]);
    assert.deepEqual(stored.map((r) => r.name), ['kitchen', 'living room']);
    await page.waitForFunction(() => window.semmapViewer.regions().length === 2, null,
                               { timeout: TIMEOUT_MS });
    assert.equal(await viewer(() => window.notReloaded), true);
    const listed = (await api('/regions')).regions;
    assert.deepEqual(await viewer(() => window.semmapViewer.regions()),
                     listed.map((r) => r.name).sort());
    assert.deepEqual((await api('')).regions, listed);
    const outlines = await viewer(() => window.semmapViewer.regionOutlines());
    for (const region of listed) {
      const drawn = outlines.find((o) => o.name === region.name);
      assert.ok(drawn, `${region.name} is not drawn`);
      assert.equal(drawn.points.length, region.polygon.length);
      drawn.points.forEach(([x, y, z], i) => {
        assert.ok(Math.abs(x - region.polygon[i][0]) < EPS && Math.abs(y - region.polygon[i][1]) <
                  EPS, `${region.name} vertex ${i}: ${[x, y]} against ${region.polygon[i]}`);
        // On its floor (just above it, so that the grid does not hide it).
        const floor = region.floor_z_m ?? 0;
        assert.ok(z >= floor && z < floor + 0.05, `${region.name} drawn at z = ${z}`);
      });
    }
    assert.equal(await page.locator('#regions').textContent(), 'kitchen, living room');
    // They stay through the rest of the sequence, replayed while the page is open.
    await h.replay(t, server.url, session, sequence, { resume: true });
    await page.waitForFunction((n) => window.semmapViewer.frames === n, ALL_FRAMES,
                               { timeout: TIMEOUT_MS });
    assert.deepEqual(await viewer(() => window.semmapViewer.regions()), ['kitchen', 'living room']);
  });

  it('outlines the objects of an asked phrase as the API answers them, and shows the parse', async () => {
    for (const phrase of ['the oven', 'all bottles']) {
      const expected = await query(phrase);
      assert.ok(expected.objects.length > 0, `${phrase}: the API answers no objects`);
      const shown = await ask(phrase);
      assert.equal(shown.state, 'answered', JSON.stringify(shown));
      assert.deepEqual(await viewer(() => window.semmapViewer.highlighted()), idsOf(expected),
                       phrase);
      assert.equal(await viewer(() => window.semmapViewer.askReading()), expected.reading);
      assert.equal(await viewer(() => window.semmapViewer.askError()), null);
      assert.equal(await viewer(() => window.semmapViewer.goalMarker()), null, phrase);
      // The parse panel names the head class; the object table marks the answered rows.
      const head = expected.parse.object.head_class;
      assert.match(await page.locator('#ask-parse').textContent(),
                   new RegExp(`^object: .*\\[class ${head}\\b`, 'm'));
      for (const id of idsOf(expected)) {
        assert.match(await page.locator(`#objects tr[data-object="${id}"]`).getAttribute('class'),
                     /answered/);
      }
    }
    assert.equal(await page.locator('#objects tr.answered').count(),
                 idsOf(await query('all bottles')).length);
  });

  it('draws the goal of an order where the API puts it, for an object and for a region', async () => {
    for (const phrase of ['go to the oven', 'go to the kitchen']) {
      const expected = await api(`/goal?q=${encodeURIComponent(phrase)}`);
      const shown = await ask(phrase);
      assert.equal(shown.state, 'answered', JSON.stringify(shown));
      const marker = await viewer(() => window.semmapViewer.goalMarker());
      assert.ok(marker, `${phrase}: no goal drawn`);
      const pose = expected.goal;
      const yaw = pose.yaw;
      assert.ok(Math.abs(marker.x - pose.position[0]) < 1e-9 &&
                Math.abs(marker.y - pose.position[1]) < 1e-9,
                `${phrase}: marker at ${marker.x}, ${marker.y}, the API's goal at ${pose.position}`);
      // The arrow's heading read back from its rotation.
      assert.ok(Math.abs(Math.atan2(Math.sin(marker.yaw - yaw), Math.cos(marker.yaw - yaw))) <
                1e-6, `${phrase}: yaw ${marker.yaw} against ${yaw}`);
      assert.deepEqual(await viewer(() => window.semmapViewer.highlighted()),
                       idsOf(expected.query));
    }
    // The region goal lies in the kitchen.
    const kitchen = (await api('/regions')).regions.find((r) => r.name === 'kitchen');
    const { x, y } = await viewer(() => window.semmapViewer.goalMarker());
    const xs = kitchen.polygon.map((p) => p[0]);
    const ys = kitchen.polygon.map((p) => p[1]);
    assert.ok(x > Math.min(...xs) && x < Math.max(...xs) && y > Math.min(...ys) &&
              y < Math.max(...ys), `the kitchen's goal at ${x}, ${y}`);
  });

  it('shows the server\'s message and suggestions for a word it cannot read, and asks again on a click', async () => {
    const phrase = 'the ovvvn';
    const r = await h.requestJson('GET', `${base()}/query?q=${encodeURIComponent(phrase)}`);
    assert.equal(r.status, 400, JSON.stringify(r.body));
    const expected = r.body.error;
    assert.ok(expected.phrase.suggestions.includes('oven'), JSON.stringify(expected));
    const shown = await ask(phrase);
    assert.equal(shown.state, 'error');
    assert.equal(shown.status, 400);
    assert.equal(await viewer(() => window.semmapViewer.askError()), expected.message);
    assert.deepEqual(await viewer(() => window.semmapViewer.askSuggestions()),
                     expected.phrase.suggestions);
    // Nothing of the last answer stays drawn.
    assert.deepEqual(await viewer(() => window.semmapViewer.highlighted()), []);
    assert.equal(await viewer(() => window.semmapViewer.goalMarker()), null);
    // A suggestion takes the word's place and is asked.
    await page.click('#ask-suggestions button:text-is("oven")');
    await page.waitForFunction(() => window.semmapViewer.lastAsk?.phrase === 'the oven' &&
                               window.semmapViewer.lastAsk.state === 'answered');
    assert.equal(await page.inputValue('#ask-phrase'), 'the oven');
    assert.deepEqual(await viewer(() => window.semmapViewer.highlighted()),
                     idsOf(await query('the oven')));
    // A phrase that stops short names what may come next, with no word to put in place.
    const short = await h.requestJson('GET', `${base()}/query?q=${encodeURIComponent('go to the')}`);
    assert.equal(short.status, 400, JSON.stringify(short.body));
    const stopped = await ask('go to the');
    assert.equal(stopped.status, 400);
    assert.equal(await viewer(() => window.semmapViewer.askError()), short.body.error.message);
    assert.deepEqual(await viewer(() => window.semmapViewer.askSuggestions()), []);
    assert.equal(await page.locator('#ask-suggestions').textContent(),
                 `expected: ${short.body.error.phrase.suggestions.join('; ')}`);
  });

  it('draws a localization\'s pose where the API found it and outlines its matched objects', async () => {
    assert.equal(await viewer(() => window.semmapViewer.localizedMarker()), null);
    // A frame of the sequence from a prior 10 cm and 3 degrees off (semmap localize); the page
    // draws it from the session's localized event.
    const answer = await h.localize(t, server.url, session, sequence, 10, '0.1,3');
    assert.ok(answer.hypotheses.length > 0, JSON.stringify(answer));
    const best = answer.hypotheses[0];
    await page.waitForFunction(() => window.semmapViewer.lastLocalized !== null, null,
                               { timeout: TIMEOUT_MS });
    const drawn = await viewer(() => window.semmapViewer.localizedMarker());
    const [qx, qy, qz, qw] = best.pose.rotation;
    const yaw = Math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz));
    assert.ok(Math.abs(drawn.x - best.pose.translation[0]) < EPS &&
              Math.abs(drawn.y - best.pose.translation[1]) < EPS, JSON.stringify(drawn));
    assert.ok(Math.abs(Math.atan2(Math.sin(drawn.yaw - yaw), Math.cos(drawn.yaw - yaw))) < 1e-4,
              `drawn yaw ${drawn.yaw} against ${yaw}`);
    // The matched objects, each outlined once (those still in the object list: all of them, as
    // the map did not change).
    const objects = (await api('/objects')).objects.map((o) => o.id);
    const matched = [...new Set(best.matches.map((m) => m.object))]
        .filter((id) => objects.includes(id)).sort((a, b) => a - b);
    assert.ok(matched.length > 0, 'no matched object is in the object list');
    assert.deepEqual(await viewer(() => window.semmapViewer.localizedObjects()), matched);
    const shown = await viewer(() => window.semmapViewer.lastLocalized);
    assert.equal(shown.state, answer.accepted && !answer.ambiguous ? 'accepted'
                              : (answer.ambiguous ? 'ambiguous' : 'not accepted'));
    assert.match(await page.locator('#localized').textContent(), /^localize(:| fused)/);
  });

  it('says which part of a phrase found nothing', async () => {
    const phrase = 'the bottle on the oven';
    const r = await h.requestJson('GET', `${base()}/query?q=${encodeURIComponent(phrase)}`);
    assert.equal(r.status, 404, JSON.stringify(r.body));
    const shown = await ask(phrase);
    assert.equal(shown.state, 'error');
    assert.equal(shown.status, 404);
    assert.equal(shown.failedPart, r.body.error.phrase.failed_part);
    const text = await viewer(() => window.semmapViewer.askError());
    assert.ok(text.startsWith(r.body.error.message), text);
    if (r.body.error.phrase.failed_part) {
      assert.ok(text.includes(r.body.error.phrase.failed_part), text);
    }
    assert.deepEqual(await viewer(() => window.semmapViewer.askSuggestions()), []);
    assert.deepEqual(await viewer(() => window.semmapViewer.highlighted()), []);
  });
});

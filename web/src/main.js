// The viewer's page: picks a session, loads its map, objects, trajectory, grid and regions,
// keeps them live from the session's event stream, answers nearest-object queries and asks
// phrases ("the cup on the table", "go to the kitchen").
import { Api } from './api.js';
import { goalPose, parseOutline, replaceWord } from './ask.js';
import { gridFloor, parseGridYaml, parsePgm } from './grid.js';
import { localizedPose, localizedState, localizedSummary, matchedObjects } from './localize.js';
import { MapView } from './scene.js';
import { decodeVoxelPage } from './voxels.js';

const $ = (selector) => document.querySelector(selector);
const RATE_WINDOW_MS = 5000;
const GREY = '#999999';  // a class whose colour is not known yet
// An asked phrase's objects: thick dark outlines, unlike any class colour, the selection's blue
// or the nearest answer's orange.
const ANSWER_COLOUR = '#1f2328';
const ANSWER_WIDTH_PX = 4;
const ASK_GOAL_COLOUR = '#bf3989';
// A localization: fused or accepted, else (ambiguous, not accepted) a warning colour.
const LOCALIZED_COLOUR = '#1a7f37';
const LOCALIZED_DOUBT_COLOUR = '#bc4c00';
const LOCALIZED_WIDTH_PX = 3;

const api = new Api();
api.askToken = async () => window.prompt('This semmapd needs its access token:');
const view = new MapView($('#view'));

// The state of the open session; replaced when another one is picked.
let current = null;

// What the browser tests read: the drawn state, not the API's.
const hook = {
  state: 'starting',  // loading, ready, error
  session: null,
  sequence: 0,  // the last frame whose cells are drawn
  frames: 0,
  rate: 0,  // frames/s, as shown
  objects: 0,
  lastNearest: null,
  error: null,
  // Instances per class in the draw calls of the last render.
  counts: () => view.voxels.drawnCounts(),
  colours: () => Object.fromEntries([...view.voxels.layers].map(([n, l]) => [n, l.colour])),
  idle: () => !view.renderPending,
  visible: () => Object.fromEntries([...view.voxels.layers.keys()].map(
      (name) => [name, view.voxels.isVisible(name)])),
  drawCalls: () => view.lastDrawCalls,
  poses: () => current?.poses.length ?? 0,
  // The last download of the map: pages, cells and milliseconds from the first request to the
  // last page's cells being in the instance buffers.
  lastLoad: null,
  // Mean milliseconds of `frames` renders, each waited for by reading a pixel back (for
  // web/bench/).
  renderMs: (frames) => {
    const gl = view.renderer.getContext();
    const pixel = new Uint8Array(4);
    const start = performance.now();
    for (let i = 0; i < frames; ++i) {
      view.controls.rotateLeft(0.01);
      view.controls.update();
      view.render();
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel);
    }
    return (performance.now() - start) / frames;
  },
  voxelLayers: () => view.voxels.group.children.filter((m) => m.visible &&
                                                           m.geometry.instanceCount > 0).length,
  // The ask box: the ids of the objects outlined as the answer (sorted), the goal pose drawn
  // ({x, y, yaw} or null), the names of the regions drawn (sorted), the reading shown, the
  // error shown (or null) and the suggestions offered.
  highlighted: () => view.overlayObjects('answer').sort((a, b) => a - b),
  goalMarker: () => view.drawnPose('ask-goal'),
  regions: () => view.regionNames().sort(),
  regionOutlines: () => view.regionOutlines(),
  askReading: () => $('#ask-reading').textContent,
  askError: () => ($('#ask-result').classList.contains('error') ?
                   $('#ask-result').textContent : null),
  askSuggestions: () => [...document.querySelectorAll('#ask-suggestions button')].map(
      (b) => b.textContent),
  // The last phrase asked and how it ended: {phrase, state: pending | answered | error, ...}.
  lastAsk: null,
  // The last localized event as drawn: {state, pose ({x, y, yaw} or null), objects (outlined
  // ids, sorted), summary}; null before any.
  lastLocalized: null,
  localizedMarker: () => view.drawnPose('localized'),
  localizedObjects: () => view.overlayObjects('localized-objects').sort((a, b) => a - b),
};
window.semmapViewer = hook;

function message(text) {
  $('#message').textContent = text;
}

function fmt(x, digits = 2) {
  return Number(x).toFixed(digits);
}

function point(p) {
  return p.map((x) => fmt(x)).join(', ');
}

class SessionView {
  constructor(id) {
    this.id = id;
    this.path = `/v1/sessions/${id}`;
    this.abort = new AbortController();
    this.colours = new Map();  // class name -> '#rrggbb'
    this.objects = [];
    this.poses = [];
    this.frameTimes = [];
    this.pending = [];  // map events that arrived while the map was downloading
    this.objectsSequence = 0;
    this.loading = true;
    this.selected = null;
    this.nearest = null;
    this.startPoint = null;
    this.regions = [];
    this.answered = new Set();  // the ids of the asked phrase's objects
    this.askSequence = 0;  // an answer to an older question is dropped
    // The rate falls back to 0 when frames stop arriving.
    this.rateTimer = setInterval(() => this.showRate(), 1000);
  }

  close() {
    this.abort.abort();
    clearInterval(this.rateTimer);
  }

  async open() {
    hook.state = 'loading';
    hook.session = this.id;
    view.voxels.clear();
    view.setGrid(null);
    view.setTrajectory([]);
    for (const tag of ['selected', 'nearest', 'nearest-line', 'goal', 'start', 'answer',
                       'answer-region', 'ask-goal', 'localized', 'localized-objects']) {
      view.clearOverlays(tag);
    }
    $('#localized').textContent = 'none yet';
    this.localized = null;
    view.setRegions([]);
    clearAskPanel();
    // Listening first: every frame fused from then on lists its cells, so that the cells of
    // frames fused during the download are not lost.
    let streaming;
    const connected = new Promise((resolve) => {
      streaming = api.stream(`${this.path}/events`, {
        signal: this.abort.signal,
        onOpen: resolve,
        onEvent: (type, data) => this.onEvent(type, data),
        onError: (e) => message(`event stream: ${e.message}`),
      });
    });
    // The stream returns only for good (the session is gone, or another one was picked).
    const ended = streaming.then(() => {
      throw new Error('the session has no event stream (deleted?)');
    });
    await Promise.race([connected, ended]);
    await this.reload();
  }

  async reload() {
    this.loading = true;
    this.pending = [];
    const details = await api.json(this.path);
    this.name = details.name;
    for (const c of details.classes) this.colours.set(c.name, c.colour);
    hook.frames = details.frames;
    $('#frames').textContent = details.frames;
    if (details.regions) {
      this.setRegions(details.regions);
    } else {
      this.refreshRegions();
    }
    await this.loadMap();
    const [objects, trajectory] = await Promise.all([
      api.json(`${this.path}/objects`), api.json(`${this.path}/trajectory`)]);
    this.setObjects(objects.objects, objects.sequence);
    this.poses = trajectory.poses;
    view.setTrajectory(this.poses);
    if (details.grid) await this.loadGrid();
    if (this.abort.signal.aborted) return;
    this.frameOnce();
    hook.state = 'ready';
  }

  async loadMap() {
    const start = performance.now();
    view.voxels.clear();
    let pages = 0;
    let after = null;
    let first = null;
    let last = null;
    do {
      const query = after === null ? '' : `&after=${after}`;
      const page = decodeVoxelPage(await api.binary(`${this.path}/map?format=voxels${query}`));
      if (this.abort.signal.aborted) return;
      first ??= page.header;
      last = page.header;
      for (const c of page.header.classes) this.colours.set(c.name, c.colour);
      view.voxels.addPage(page);
      ++pages;
      after = page.header.next;
    } while (after !== null);
    hook.lastLoad = { pages, cells: view.voxels.index.size, ms: performance.now() - start };
    // Every page was read at or after the first one's frame: older events are in the pages,
    // newer ones are applied on top, in order (each sets its cells to their state then).
    this.loading = false;
    const pending = this.pending.filter((e) => e.sequence > first.sequence);
    this.pending = [];
    hook.sequence = last.sequence;
    for (const e of pending) this.applyMap(e);
    this.updateLegend();
    view.requestRender();
  }

  async loadGrid() {
    const [yaml, image] = await Promise.all([
      api.text(`${this.path}/grid?part=yaml`), api.binary(`${this.path}/grid?part=image`)]);
    view.setGrid(gridFloor(parseGridYaml(yaml), parsePgm(image)));
  }

  onEvent(type, data) {
    if (this.abort.signal.aborted) return;
    switch (type) {
      case 'frame':
        this.onFrame(data);
        break;
      case 'map':
        if (data.omitted) {
          this.reloadSoon();
        } else if (this.loading) {
          this.pending.push(data);
        } else {
          this.applyMap(data);
        }
        break;
      case 'objects':
        this.setObjects(data.objects, data.sequence);
        if (this.localized) this.outlineLocalized();
        break;
      case 'localized':
        this.showLocalized(data);
        break;
      case 'regions':
        if (data.regions) {
          this.setRegions(data.regions);
        } else {
          this.refreshRegions();
        }
        break;
      case 'grid':
        this.loadGrid();
        break;
      case 'reset':
      case 'resync':
        this.reloadSoon();
        break;
      case 'deleted':
        message('this session was deleted');
        this.close();
        refreshSessions();
        break;
      default:
        break;
    }
  }

  reloadSoon() {
    if (this.reloading) return;
    this.reloading = setTimeout(async () => {
      this.reloading = null;
      await this.reload();
    }, 200);
  }

  onFrame(data) {
    hook.frames = data.sequence;
    $('#frames').textContent = data.sequence;
    const option = [...$('#session').options].find((o) => o.value === this.id);
    if (option) option.textContent = `${this.name} (${data.sequence} frames)`;
    this.frameTimes.push(performance.now());
    this.showRate();
    const last = this.poses[this.poses.length - 1];
    if (data.robot_pose && !(last && last.sequence >= data.sequence)) {
      this.poses.push({ sequence: data.sequence, stamp: data.stamp, ...data.robot_pose });
      view.setTrajectory(this.poses);
    }
  }

  // Frames per second over the last RATE_WINDOW_MS: the frames that arrived in it, over the
  // window (or, while it fills, over the time since the first of them).
  showRate() {
    const now = performance.now();
    while (this.frameTimes.length && now - this.frameTimes[0] > RATE_WINDOW_MS) {
      this.frameTimes.shift();
    }
    const n = this.frameTimes.length;
    const span = n > 1 ? Math.max(now - this.frameTimes[0], 1000) : RATE_WINDOW_MS;
    const rate = n > 1 ? (n - 1) / (span / 1000) : 0;
    hook.rate = rate;
    $('#rate').textContent = fmt(rate, 1);
  }

  // Points the camera at the map the first time it has cells.
  frameOnce() {
    if (this.framed || view.voxels.index.size === 0) return;
    this.framed = true;
    view.frameAll();
  }

  // The colour of a class, or undefined (drawn grey) until the session's details name it: an
  // event names a class it has never shown, the details list every class's colour.
  colourOf(name) {
    const colour = this.colours.get(name);
    if (colour === undefined && !this.colourRequest) {
      this.colourRequest = api.json(this.path).then((details) => {
        for (const c of details.classes) {
          this.colours.set(c.name, c.colour);
          if (view.voxels.layers.has(c.name)) view.voxels.layer(c.name, c.colour);
        }
        this.setObjects(this.objects);
        view.requestRender();
      }).catch((e) => message(e.message)).finally(() => {
        this.colourRequest = null;
      });
    }
    return colour;
  }

  applyMap(event) {
    view.voxels.applyEvent(event, (name) => this.colourOf(name));
    this.frameOnce();
    hook.sequence = Math.max(hook.sequence, event.sequence);
    this.updateLegend();
    view.requestRender();
  }

  // The objects after frame `sequence`; an older list (a fetch overtaken by events) is ignored.
  setObjects(objects, sequence = this.objectsSequence) {
    if (sequence < this.objectsSequence) return;
    this.objectsSequence = sequence;
    this.objects = objects;
    hook.objects = objects.length;
    const body = $('#objects tbody');
    body.replaceChildren(...objects.map((o) => {
      const row = document.createElement('tr');
      row.dataset.object = o.id;
      row.innerHTML = `<td>${o.id}</td><td><span class="swatch"></span> ${escapeHtml(o.class)}</td>` +
          `<td class="n">${fmt(o.confidence)}</td><td class="n">${o.observations}</td>` +
          `<td class="n">${fmt(o.last_seen, 1)}</td>`;
      row.querySelector('.swatch').style.background = this.colourOf(o.class) ?? GREY;
      row.classList.toggle('selected', o.id === this.selected);
      row.classList.toggle('nearest', o.id === this.nearest);
      row.classList.toggle('answered', this.answered.has(o.id));
      row.addEventListener('click', () => this.select(o.id));
      return row;
    }));
    if (this.selected !== null) this.showSelected(false);
    this.updateLegend();
    this.updateClassChoice();
  }

  select(id) {
    this.selected = id;
    for (const row of document.querySelectorAll('#objects tbody tr')) {
      row.classList.toggle('selected', Number(row.dataset.object) === id);
    }
    this.showSelected(true);
  }

  showSelected(frame) {
    const o = this.objects.find((x) => x.id === this.selected);
    if (!o) {
      view.clearOverlays('selected');
      $('#details').textContent = '';
      return;
    }
    view.showBox('selected', o.box, '#0969da');
    if (frame) view.frame(o.box);
    $('#details').textContent = [
      `object ${o.id}: ${o.class}`,
      `confidence ${fmt(o.confidence, 3)}, ${o.voxels} voxels, ${o.observations} observations`,
      `centroid ${point(o.centroid)} m`,
      `box ${point(o.box.min)} .. ${point(o.box.max)} m`,
      `first seen ${fmt(o.first_seen, 2)} s, last seen ${fmt(o.last_seen, 2)} s`,
    ].join('\n');
  }

  updateLegend() {
    const counts = view.voxels.counts();
    const objects = {};
    for (const o of this.objects) objects[o.class] = (objects[o.class] ?? 0) + 1;
    const names = [...new Set([...Object.keys(counts), ...Object.keys(objects)])].sort();
    const body = $('#legend tbody');
    const rows = new Map([...body.children].map((r) => [r.dataset.class, r]));
    body.replaceChildren(...names.map((name) => {
      let row = rows.get(name);
      if (!row) {
        row = document.createElement('tr');
        row.dataset.class = name;
        row.innerHTML = '<td><span class="swatch"></span></td><td class="name"></td>' +
            '<td class="n voxels"></td><td class="n objects"></td>';
        row.querySelector('.name').textContent = name;
        row.addEventListener('click', () => {
          view.voxels.setVisible(name, !view.voxels.isVisible(name));
          row.classList.toggle('hidden', !view.voxels.isVisible(name));
          view.requestRender();
        });
      }
      row.querySelector('.swatch').style.background = this.colourOf(name) ?? GREY;
      row.querySelector('.voxels').textContent = counts[name] ?? 0;
      row.querySelector('.objects').textContent = objects[name] ?? 0;
      row.classList.toggle('hidden', !view.voxels.isVisible(name));
      return row;
    }));
  }

  updateClassChoice() {
    const select = $('#nearest-class');
    const names = [...new Set(this.objects.map((o) => o.class))].sort();
    const chosen = select.value;
    if ([...select.options].map((o) => o.value).join() === names.join()) return;
    select.replaceChildren(...names.map((name) => new Option(name, name)));
    if (names.includes(chosen)) select.value = chosen;
  }

  // The regions come with the session's details (each reload, with the objects) and with the
  // "regions" event of a PUT; this fetches them when either lacks them.
  async refreshRegions() {
    try {
      const { regions } = await api.json(`${this.path}/regions`);
      if (!this.abort.signal.aborted) this.setRegions(regions);
    } catch (e) {
      if (!this.abort.signal.aborted) message(`regions: ${e.message}`);
    }
  }

  setRegions(regions) {
    const same = JSON.stringify(regions) === JSON.stringify(this.regions);
    this.regions = regions;
    $('#regions').textContent = regions.length ?
      regions.map((r) => r.name).join(', ') : 'none';
    if (!same || view.regionNames().length !== regions.length) view.setRegions(regions);
  }

  /** Asks the phrase in the ask box: its objects outlined, its goal drawn, its parse shown. */
  async ask(phrase = $('#ask-phrase').value.trim()) {
    const sequence = ++this.askSequence;
    clearAskPanel();
    hook.lastAsk = { phrase, state: 'pending' };
    const fromPoint = $('#ask-from-point').checked;
    if (!phrase || (fromPoint && !this.startPoint)) {
      this.showAskError(phrase, { status: 0, code: 'local', error: null,
                                  message: phrase ? 'click the map to pick the start'
                                                  : 'type a phrase, e.g. "the cup on the table"' });
      return;
    }
    const from = fromPoint ? `&from=${this.startPoint.join(',')}` : '';
    const q = `q=${encodeURIComponent(phrase)}${from}`;
    try {
      const answer = await api.json(`${this.path}/query?${q}`);
      let goal = null;
      let goalError = null;
      if (answer.goal) {
        try {
          goal = await api.json(`${this.path}/goal?${q}`);
        } catch (e) {
          goalError = e;
        }
      }
      if (sequence !== this.askSequence || this.abort.signal.aborted) return;
      this.showAnswer(phrase, answer, goal, goalError);
    } catch (e) {
      if (sequence !== this.askSequence || this.abort.signal.aborted) return;
      this.showAskError(phrase, e);
    }
  }

  showAnswer(phrase, answer, goal, goalError) {
    const ranked = answer.objects ?? [];
    this.markAnswered(ranked.map((r) => r.object.id));
    view.showFatBoxes('answer', ranked.map((r) => ({ id: r.object.id, box: r.object.box })),
                      ANSWER_COLOUR, ANSWER_WIDTH_PX);
    const region = answer.region ?? goal?.region ?? null;
    if (region) {
      view.showFatLoop('answer-region', region.polygon, region.floor_z_m ?? 0, ANSWER_COLOUR,
                       ANSWER_WIDTH_PX);
    } else {
      view.clearOverlays('answer-region');
    }
    $('#ask-reading').textContent = answer.reading;
    const lines = [];
    if (answer.parse?.object?.determiner === 'how many') {
      lines.push(`how many: ${answer.count}`);
    }
    if (ranked.length) {
      const listed = ranked.map((r) => {
        const o = r.object;
        const far = r.distance_m !== undefined ? ` at ${fmt(r.distance_m)} m` : '';
        return `${o.class} #${o.id}${far}`;
      });
      lines.push(`${ranked.length} object${ranked.length === 1 ? '' : 's'}` +
                 ` (best first, by ${answer.rank_by}): ${listed.join(', ')}`);
    }
    if (region) lines.push(`region: ${region.name}`);
    if (answer.ambiguous) lines.push('ambiguous: several objects fit as well, all are shown');
    if (answer.note) lines.push(answer.note);
    let pose = null;
    if (goal) {
      pose = goalPose(goal);
      view.showPose('ask-goal', pose.position, pose.yaw, ASK_GOAL_COLOUR);
      lines.push(`goal (${point(pose.position.slice(0, 2))}), yaw ${fmt(pose.yaw)} rad`);
    } else {
      view.clearOverlays('ask-goal');
      if (goalError) lines.push(`no goal: ${goalError.message}`);
    }
    const result = $('#ask-result');
    result.textContent = lines.join('\n');
    result.className = 'found';
    $('#ask-parse').textContent = answer.parse ? parseOutline(answer.parse).join('\n') : '';
    hook.lastAsk = { phrase, state: 'answered', objects: ranked.map((r) => r.object.id),
                     region: region?.name ?? null, goal: pose,
                     goalError: goalError?.message ?? null };
  }

  /** A localized event: its best pose drawn, its matched objects outlined, a line about it. */
  showLocalized(event) {
    this.localized = event;
    const pose = localizedPose(event);
    const state = localizedState(event);
    const colour = state === 'fused' || state === 'accepted' ? LOCALIZED_COLOUR
                                                             : LOCALIZED_DOUBT_COLOUR;
    if (pose) {
      view.showPose('localized', pose.position, pose.yaw, colour);
    } else {
      view.clearOverlays('localized');
    }
    this.outlineLocalized();
    const line = $('#localized');
    line.textContent = localizedSummary(event);
    line.className = state === 'fused' || state === 'accepted' ? 'found' : 'error';
    hook.lastLocalized = {
      state, summary: line.textContent,
      pose: pose ? { x: pose.position[0], y: pose.position[1], yaw: pose.yaw } : null,
      objects: matchedObjects(event, this.objects).map((o) => o.id).sort((a, b) => a - b),
    };
  }

  // The last localization's matched objects, outlined from the object list as it is now (a
  // fused frame's objects event comes before its localized event, and may regroup them).
  outlineLocalized() {
    const event = this.localized;
    const state = localizedState(event);
    const colour = state === 'fused' || state === 'accepted' ? LOCALIZED_COLOUR
                                                             : LOCALIZED_DOUBT_COLOUR;
    view.showFatBoxes('localized-objects', matchedObjects(event, this.objects), colour,
                      LOCALIZED_WIDTH_PX);
  }

  showAskError(phrase, e) {
    this.markAnswered([]);
    for (const tag of ['answer', 'answer-region', 'ask-goal']) view.clearOverlays(tag);
    const failed = e.error?.phrase ?? null;
    const result = $('#ask-result');
    const lines = [e.message];
    if (failed?.failed_part) lines.push(`nothing found for: ${failed.failed_part}`);
    result.textContent = lines.join('\n');
    result.className = 'error';
    const suggestions = failed?.suggestions ?? [];
    const box = $('#ask-suggestions');
    if (suggestions.length && !failed.word) {
      // The phrase stopped short ("go to the"): what may come there, not words to put in place.
      box.append(`expected: ${suggestions.join('; ')}`);
    } else if (suggestions.length) {
      box.append(`did you mean (for "${failed.word}"): `);
      for (const word of suggestions) {
        const button = document.createElement('button');
        button.type = 'button';
        button.textContent = word;
        const corrected = replaceWord(phrase, failed, word);
        button.disabled = corrected === null;
        button.addEventListener('click', () => {
          $('#ask-phrase').value = corrected;
          this.ask(corrected);
        });
        box.append(button, ' ');
      }
    }
    hook.lastAsk = { phrase, state: 'error', status: e.status, code: e.code, message: e.message,
                     word: failed?.word ?? null, suggestions,
                     failedPart: failed?.failed_part ?? null };
  }

  markAnswered(ids) {
    this.answered = new Set(ids);
    for (const row of document.querySelectorAll('#objects tbody tr')) {
      row.classList.toggle('answered', this.answered.has(Number(row.dataset.object)));
    }
  }

  setStart(p) {
    this.startPoint = p;
    $('#start-point').textContent = `(${point(p)})`;
    document.querySelector('input[name=start][value=point]').checked = true;
    view.showStart(p);
  }

  async findNearest() {
    const cls = $('#nearest-class').value;
    const result = $('#nearest-result');
    result.className = '';
    if (!cls) {
      result.textContent = 'no objects yet';
      return;
    }
    const fromPoint = document.querySelector('input[name=start]:checked').value === 'point';
    if (fromPoint && !this.startPoint) {
      result.textContent = 'click the map to pick the start';
      return;
    }
    const from = fromPoint ? `&from=${this.startPoint.join(',')}` : '';
    const q = `class=${encodeURIComponent(cls)}${from}`;
    try {
      const answer = await api.json(`${this.path}/nearest?${q}`);
      const o = answer.object;
      this.nearest = o.id;
      for (const row of document.querySelectorAll('#objects tbody tr')) {
        row.classList.toggle('nearest', Number(row.dataset.object) === o.id);
      }
      view.showBox('nearest', o.box, '#e36209', 3);
      view.showNearest(answer.from, o.centroid, '#e36209');
      if (!fromPoint) view.clearOverlays('start');
      let text = `${o.class} #${o.id} at ${fmt(answer.distance_m)} m`;
      if (answer.path_length_m !== undefined) text += ` (path ${fmt(answer.path_length_m)} m)`;
      let goal = null;
      try {
        const g = await api.json(`${this.path}/goal?object=${o.id}${from}`);
        goal = g.goal;
        view.showGoal(goal.position, goal.yaw);
        text += `; goal ${point(goal.position.slice(0, 2))}, yaw ${fmt(goal.yaw)} rad`;
      } catch (e) {
        view.clearOverlays('goal');
        text += `; no goal: ${e.message}`;
      }
      result.textContent = text;
      result.className = 'found';
      hook.lastNearest = { class: cls, object: o.id, distance_m: answer.distance_m,
                           from: answer.from, metric: answer.metric, goal };
    } catch (e) {
      result.textContent = e.message;
      view.clearOverlays('nearest');
      view.clearOverlays('nearest-line');
      view.clearOverlays('goal');
      hook.lastNearest = { class: cls, object: null, error: e.message };
    }
  }
}

function clearAskPanel() {
  for (const id of ['#ask-reading', '#ask-result', '#ask-suggestions', '#ask-parse']) {
    $(id).replaceChildren();
  }
  $('#ask-result').className = '';
}

function escapeHtml(text) {
  const div = document.createElement('div');
  div.textContent = text;
  return div.innerHTML;
}

async function openSession(id) {
  current?.close();
  current = null;
  message('');
  if (!id) return;
  const session = new SessionView(id);
  current = session;
  const url = new URL(window.location);
  url.searchParams.set('session', id);
  window.history.replaceState(null, '', url);
  try {
    await session.open();
  } catch (e) {
    hook.state = 'error';
    hook.error = e.message;
    message(e.message);
  }
}

async function refreshSessions() {
  const { sessions } = await api.json('/v1/sessions');
  const select = $('#session');
  const chosen = current?.id ?? new URL(window.location).searchParams.get('session');
  select.replaceChildren(...sessions.map((s) => new Option(
      `${s.name} (${s.frames} frames)`, s.id)));
  if (sessions.length === 0) {
    message('no sessions yet: create one and post frames (see the README)');
    hook.state = 'ready';
    return null;
  }
  const id = sessions.some((s) => s.id === chosen) ? chosen : sessions[sessions.length - 1].id;
  select.value = id;
  return id;
}

// A click that did not move the camera picks a point.
let down = null;
$('#view').addEventListener('pointerdown', (e) => {
  down = [e.clientX, e.clientY];
});
$('#view').addEventListener('pointerup', (e) => {
  if (!down || !current) return;
  const moved = Math.hypot(e.clientX - down[0], e.clientY - down[1]);
  down = null;
  if (moved > 4) return;
  const hit = view.pick(e.clientX, e.clientY);
  if (hit) current.setStart(hit.point);
});
$('#session').addEventListener('change', (e) => openSession(e.target.value));
$('#nearest-go').addEventListener('click', () => current?.findNearest());
$('#ask').addEventListener('submit', (e) => {
  e.preventDefault();
  current?.ask();
});
// Each event asks for its own render; the camera's own changes ask through the controls.
window.addEventListener('resize', () => view.resize());

refreshSessions().then(openSession).catch((e) => {
  hook.state = 'error';
  hook.error = e.message;
  message(e.message);
});

// What the browser tests and the screenshot script share: a real semmapd on a free port, a
// synthetic recorded sequence, the frames posted into a session, and headless Chromium.
import { spawn, spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { createInterface } from 'node:readline';

/** Paths from the environment (set by CTest), or the build tree's defaults. */
export function tools() {
  const build = resolve(process.env.SEMMAP_BUILD_DIR ??
                        fileURLToPath(new URL('../../build', import.meta.url)));
  return {
    semmapd: process.env.SEMMAPD ?? join(build, 'bin/semmapd'),
    semmapData: process.env.SEMMAP_DATA ?? join(build, 'bin/semmap-data'),
    webRoot: process.env.SEMMAP_WEB_ROOT ?? join(build, 'web'),
    chromium: process.env.CHROMIUM ?? '/usr/bin/chromium',
  };
}

/** Why the browser tests cannot run here, or null. */
export async function missing(t) {
  if (!existsSync(t.chromium)) {
    return `no Chromium at ${t.chromium} (apt-get install chromium; scripts/install-deps.sh)`;
  }
  try {
    await import('playwright-core');
  } catch (e) {
    return 'playwright-core is not installed (npm ci in web/)';
  }
  for (const [what, path] of [['semmapd', t.semmapd], ['semmap-data', t.semmapData],
                              ['the bundled viewer', join(t.webRoot, 'index.html')]]) {
    if (!existsSync(path)) return `${what} is not built (${path})`;
  }
  return null;
}

export function tempDir(prefix) {
  return mkdtempSync(join(tmpdir(), `${prefix}-`));
}

/** Starts semmapd on a free port with its own database; resolves to {url, stop()}. */
export async function startServer(t, dataDir) {
  const child = spawn(t.semmapd, ['--port', '0', '--data-dir', join(dataDir, 'db'),
                                  '--log-requests', 'false', '--sync', 'normal',
                                  '--web-root', t.webRoot],
                      { stdio: ['ignore', 'pipe', 'inherit'] });
  const url = await new Promise((resolveUrl, reject) => {
    const lines = createInterface({ input: child.stdout });
    lines.on('line', (line) => {
      try {
        const log = JSON.parse(line);
        if (log.msg === 'listening') resolveUrl(log.url.replace(/\/$/, ''));
      } catch (e) {
        // not a log line
      }
    });
    child.on('exit', (code) => reject(new Error(`semmapd exited with ${code} at start`)));
  });
  child.stdout.resume();
  return {
    url,
    stop: () => new Promise((done) => {
      child.once('exit', done);
      child.kill('SIGTERM');
    }),
  };
}

/** Writes the synthetic demo sequence (TUM layout) of `frames` frames into a new folder. */
export function syntheticSequence(t, frames) {
  const dir = tempDir('semmap-viewer-seq');
  const r = spawnSync(t.semmapData, ['synth', '--out', dir, '--frames', String(frames)],
                      { encoding: 'utf8' });
  if (r.status !== 0) throw new Error(`semmap-data synth failed: ${r.stderr}`);
  return dir;
}

export function removeDir(dir) {
  rmSync(dir, { recursive: true, force: true });
}

export async function createSession(url, name) {
  const res = await fetch(`${url}/v1/sessions`, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ name }),
  });
  if (res.status !== 201) throw new Error(`POST /v1/sessions: ${res.status} ${await res.text()}`);
  return (await res.json()).id;
}

export async function getJson(url) {
  const res = await fetch(url);
  if (!res.ok) throw new Error(`GET ${url}: ${res.status} ${await res.text()}`);
  return res.json();
}

// ---------------------------------------------------------------------------------------------
// Posting a recorded sequence: frames [from, to) of the TUM-layout folder `dir`, in order.
// The one place that feeds frames, so that the semmap CLI's replay can take it over.

export async function postFrames(url, session, dir, from, to) {
  const seq = readSequence(dir);
  for (let i = from; i < Math.min(to, seq.frames.length); ++i) {
    const f = seq.frames[i];
    const form = new FormData();
    form.append('meta', new Blob([JSON.stringify(frameMeta(seq, i))],
                                 { type: 'application/json' }));
    form.append('color', new Blob([readFileSync(f.colour)], { type: 'image/png' }), 'color.png');
    form.append('depth', new Blob([readFileSync(f.depth)], { type: 'image/png' }), 'depth.png');
    form.append('masks', new Blob([readFileSync(f.mask)], { type: 'image/png' }), 'masks.png');
    const res = await fetch(`${url}/v1/sessions/${session}/frames`, { method: 'POST', body: form });
    if (res.status !== 201) throw new Error(`frame ${i}: ${res.status} ${await res.text()}`);
    await res.arrayBuffer();
  }
}

// The index of a sequence as semmap's dataset reader takes it (src/dataset/tum_sequence.cpp):
// rgb.txt and depth.txt in order, the i-th line of truth_cam_poses.txt for frame i,
// masks/NNNN_mask.png with masks/masks.json, intrinsics and depth factor from TUM3.yaml.
function readSequence(dir) {
  const lines = (name) => readFileSync(join(dir, name), 'utf8').split('\n')
      .map((l) => l.trim()).filter((l) => l && !l.startsWith('#'));
  const files = (name) => lines(name).map((l) => join(dir, l.split(/\s+/)[1]));
  const colours = files('rgb.txt');
  const depths = files('depth.txt');
  const poses = lines('truth_cam_poses.txt').map((l) => l.split(/\s+/).slice(1).map(Number));
  const yaml = {};
  for (const l of lines('TUM3.yaml')) {
    const m = l.match(/^([\w.]+):\s*([-\d.eE+]+)/);
    if (m) yaml[m[1]] = Number(m[2]);
  }
  const masks = JSON.parse(readFileSync(join(dir, 'masks/masks.json'), 'utf8'));
  return {
    intrinsics: { width: yaml['Camera.width'], height: yaml['Camera.height'],
                  fx: yaml['Camera.fx'], fy: yaml['Camera.fy'], cx: yaml['Camera.cx'],
                  cy: yaml['Camera.cy'] },
    depthScale: yaml.DepthMapFactor,
    instances: masks.instances.map((m) => ({ id: m.id, class: m.class, score: m.score })),
    frames: colours.map((colour, i) => ({
      colour, depth: depths[i], pose: poses[i],
      mask: join(dir, 'masks', `${String(i).padStart(4, '0')}_mask.png`),
    })),
  };
}

// The frame's meta as dataset::frameMessage writes it: the camera pose split into map ->
// base_footprint (on the floor under the camera, with its heading) -> camera_optical_frame,
// stamps 0.1 s apart, an exact pose.
function frameMeta(seq, i) {
  const [tx, ty, tz, qx, qy, qz, qw] = seq.frames[i].pose;
  const R = rotation(qx, qy, qz, qw);
  let fx = R[0][2];
  let fy = R[1][2];
  if (Math.hypot(fx, fy) < 1e-6) [fx, fy] = [-R[0][1], -R[1][1]];
  const yaw = Math.atan2(fy, fx);
  const c = Math.cos(yaw);
  const s = Math.sin(yaw);
  // T_base_camera = T_map_base^-1 * T_map_camera with T_map_base = (Rz(yaw), [tx, ty, 0]): the
  // camera stands tz above the base, turned by Rz(yaw)^T * R.
  const t = [0, 0, tz];
  const Rb = [0, 1, 2].map((r) => [0, 1, 2].map((k) => {
    const rz = [[c, s, 0], [-s, c, 0], [0, 0, 1]][r];  // Rz(yaw)^T
    return rz[0] * R[0][k] + rz[1] * R[1][k] + rz[2] * R[2][k];
  }));
  const covariance = new Array(36).fill(0);
  return {
    stamp: 0.1 * i,
    intrinsics: seq.intrinsics,
    depth_scale: seq.depthScale,
    transforms: [
      { parent: 'map', child: 'base_footprint', translation: [tx, ty, 0],
        rotation: [0, 0, Math.sin(yaw / 2), Math.cos(yaw / 2)] },
      { parent: 'base_footprint', child: 'camera_optical_frame', translation: t,
        rotation: quaternion(Rb) },
    ],
    covariance,
    instances: seq.instances,
  };
}

function rotation(x, y, z, w) {
  const n = Math.hypot(x, y, z, w);
  [x, y, z, w] = [x / n, y / n, z / n, w / n];
  return [
    [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
  ];
}

// A unit quaternion [x, y, z, w] of a rotation matrix (Shepperd's method).
function quaternion(m) {
  const trace = m[0][0] + m[1][1] + m[2][2];
  let q;
  if (trace > 0) {
    const s = Math.sqrt(trace + 1) * 2;
    q = [(m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s, s / 4];
  } else if (m[0][0] > m[1][1] && m[0][0] > m[2][2]) {
    const s = Math.sqrt(1 + m[0][0] - m[1][1] - m[2][2]) * 2;
    q = [s / 4, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s, (m[2][1] - m[1][2]) / s];
  } else if (m[1][1] > m[2][2]) {
    const s = Math.sqrt(1 + m[1][1] - m[0][0] - m[2][2]) * 2;
    q = [(m[0][1] + m[1][0]) / s, s / 4, (m[1][2] + m[2][1]) / s, (m[0][2] - m[2][0]) / s];
  } else {
    const s = Math.sqrt(1 + m[2][2] - m[0][0] - m[1][1]) * 2;
    q = [(m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, s / 4, (m[1][0] - m[0][1]) / s];
  }
  const n = Math.hypot(...q);
  return q.map((v) => v / n);
}

// ---------------------------------------------------------------------------------------------
// The browser

/** Headless Chromium (Debian's), WebGL through SwiftShader. */
export async function launchBrowser(t) {
  const { chromium } = await import('playwright-core');
  return chromium.launch({
    executablePath: t.chromium,
    headless: true,
    args: ['--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'],
  });
}

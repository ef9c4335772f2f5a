// What the browser tests and the screenshot script share: a real semmapd on a free port, a
// synthetic recorded sequence, the semmap CLI posting it into a session, and headless Chromium.
import { spawn, spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, rmSync } from 'node:fs';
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
    semmap: process.env.SEMMAP_CLI ?? join(build, 'bin/semmap'),
    webRoot: process.env.SEMMAP_WEB_ROOT ?? join(build, 'share', 'semmap', 'web'),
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
                              ['semmap', t.semmap],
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

/** A JSON request of any method: resolves to {status, body} (body null when not JSON). */
export async function requestJson(method, url, body) {
  const res = await fetch(url, {
    method,
    headers: body === undefined ? {} : { 'Content-Type': 'application/json' },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const text = await res.text();
  let json = null;
  try {
    json = JSON.parse(text);
  } catch (e) {
    // not JSON: the status says enough
  }
  return { status: res.status, body: json };
}

// ---------------------------------------------------------------------------------------------
// Feeding a session with the semmap CLI

function cli(t, url, args) {
  return new Promise((resolveRun, reject) => {
    const child = spawn(t.semmap, ['--server', url, ...args],
                        { stdio: ['ignore', 'pipe', 'pipe'] });
    let output = '';
    child.stdout.on('data', (d) => { output += d; });
    child.stderr.on('data', (d) => { output += d; });
    child.on('error', reject);
    child.on('exit', (code) => {
      if (code === 0) resolveRun(output);
      else reject(new Error(`semmap ${args.join(' ')} exited with ${code}: ${output}`));
    });
  });
}

/**
 * Posts the recorded sequence in `dir` into `session` with `semmap replay`: the first `limit`
 * frames, or with `resume` every frame the session's log does not hold yet.
 */
export function replay(t, url, session, dir, { limit, resume } = {}) {
  const args = ['replay', dir, '--session', session, '--no-progress'];
  if (limit !== undefined) args.push('--limit', String(limit));
  if (resume) args.push('--resume');
  return cli(t, url, args);
}

/** Sets the sequence's floor plan (grid.yaml + grid.pgm) as the session's occupancy grid. */
export function setGrid(t, url, session, dir) {
  return cli(t, url, ['--session', session, 'grid', 'set', join(dir, 'grid.yaml')]);
}

/**
 * Localizes frame `frame` of the sequence in `dir` in the session (semmap localize) from a prior
 * off by `offset` ("METRES,DEGREES"): resolves to the API's answer (the CLI's --json output).
 */
export async function localize(t, url, session, dir, frame, offset) {
  // A localization takes tens of seconds on the sanitized build, more on a loaded machine.
  const out = await cli(t, url, ['--json', '--timeout', '600', '--session', session, 'localize',
                                 dir, '--frame', String(frame), '--prior-offset', offset]);
  return JSON.parse(out);
}

/** Replaces the session's map with an OctoMap file (semmap import). */
export function importMap(t, url, session, file) {
  return cli(t, url, ['--session', session, 'import', file]);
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

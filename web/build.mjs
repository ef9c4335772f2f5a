// Bundles the viewer into OUT (index.html, assets/viewer.js, assets/viewer.css) for semmapd's
// static mount. Usage: node build.mjs --out DIR [--dev]
import { copyFile, mkdir } from 'node:fs/promises';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

import * as esbuild from 'esbuild';

const here = dirname(fileURLToPath(import.meta.url));
const args = process.argv.slice(2);
const outIndex = args.indexOf('--out');
if (outIndex < 0 || !args[outIndex + 1]) {
  console.error('usage: node build.mjs --out DIR [--dev]');
  process.exit(2);
}
const out = args[outIndex + 1];
const dev = args.includes('--dev');

await mkdir(join(out, 'assets'), { recursive: true });
await esbuild.build({
  entryPoints: [join(here, 'src/main.js')],
  bundle: true,
  format: 'iife',
  target: ['es2020'],
  minify: !dev,
  sourcemap: dev ? 'inline' : false,
  outfile: join(out, 'assets/viewer.js'),
  logLevel: 'warning',
});
await copyFile(join(here, 'src/viewer.css'), join(out, 'assets/viewer.css'));
await copyFile(join(here, 'index.html'), join(out, 'index.html'));
console.log(`viewer bundled into ${out}`);

// Builds vendor/three-bundle.min.js: the parts of three.js that src/viewer.js uses
// (src/three-entry.js) and its OrbitControls and Line2 addons, minified into one IIFE that defines the
// global THREE, with three.js's MIT licence at its top. tools/amfmu/replay.py inlines it into
// every replay.html (a classic <script>: no modules, no import map, works from file://).
// The output is deterministic for the versions pinned in package-lock.json; the file is
// committed so that `amfmu view` needs no Node.js. Run: npm ci && npm run build
import { build } from 'esbuild';
import { readFileSync, writeFileSync, mkdirSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const threeVersion = JSON.parse(readFileSync(join(here, 'node_modules/three/package.json'), 'utf8')).version;
const esbuildVersion = JSON.parse(readFileSync(join(here, 'node_modules/esbuild/package.json'), 'utf8')).version;
const licence = readFileSync(join(here, 'node_modules/three/LICENSE'), 'utf8').trim();
const banner = `/*! three.js ${threeVersion} (https://threejs.org), the parts used by the aerial-manipulator replay,
bundled with esbuild ${esbuildVersion} by tools/replay/build.mjs: npm ci && npm run build

${licence}
*/`;
const result = await build({
  entryPoints: [join(here, 'src/three-entry.js')],
  bundle: true,
  format: 'iife',
  globalName: 'THREE',
  minify: true,
  target: 'es2020',
  legalComments: 'none',
  write: false,
  logLevel: 'warning',
});
const code = result.outputFiles[0].text;
if (/<\/script/i.test(code)) {
  throw new Error('the bundle contains "</script": it cannot be inlined into a page as it is');
}
// `node build.mjs --out FILE` writes elsewhere (the test that the committed file is up to date)
const at = process.argv.indexOf('--out');
const out = at > 0 ? process.argv[at + 1] : join(here, 'vendor/three-bundle.min.js');
mkdirSync(dirname(out), { recursive: true });
writeFileSync(out, `${banner}\n${code}`);
console.log(`wrote ${out} (${(Buffer.byteLength(code) / 1024).toFixed(0)} KiB, three ${threeVersion})`);

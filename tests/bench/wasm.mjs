// `make bench-wasm`: the `racer bench` numbers inside wasm on node, with the machine they ran on.
// Usage: node tests/bench/wasm.mjs <pkg-dir built with wasm-pack --target nodejs> [seconds]
import { createRequire } from 'node:module';
import path from 'node:path';
import { machine } from './machine.mjs';

const [pkgDir, secondsArg] = process.argv.slice(2);
if (!pkgDir) {
  console.error('usage: node tests/bench/wasm.mjs <pkg-dir> [seconds]');
  process.exit(2);
}
const require = createRequire(import.meta.url);
const wasm = require(path.resolve(pkgDir, 'ensemble_racer.js'));
const seconds = Number(secondsArg ?? 3);
console.log(JSON.stringify({ ...JSON.parse(wasm.benchEnv(seconds)), ...JSON.parse(wasm.benchLearn(seconds)), machine: machine() }));

// Merges the fields this folder owns (package.fields.json) into the package.json that wasm-pack
// emitted, so the npm package's name, description, keywords and file list are set here rather
// than derived from Cargo.toml. Usage: node pkg-config/shape.mjs pkg/package.json
import { readFileSync, writeFileSync } from "node:fs";

const [target] = process.argv.slice(2);
if (!target) {
  console.error("usage: node pkg-config/shape.mjs <path to the emitted package.json>");
  process.exit(2);
}
const fields = JSON.parse(readFileSync(new URL("package.fields.json", import.meta.url), "utf8"));
const emitted = JSON.parse(readFileSync(target, "utf8"));
writeFileSync(target, JSON.stringify({ ...emitted, ...fields }, null, 2) + "\n");
console.log(`shaped ${target}: ${Object.keys(fields).join(", ")}`);

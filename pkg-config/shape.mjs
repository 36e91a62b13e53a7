// Shapes the folder wasm-pack emitted into the npm package: the package has the layout of www/
// (the playground's modules at the top, the wasm-bindgen glue in pkg/, where worker.js imports
// it), package.json takes the fields this folder owns (package.fields.json) over what wasm-pack
// derived from Cargo.toml, and README.md is the embedding guide here rather than the crate's.
// Usage: node pkg-config/shape.mjs pkg/package.json
import { copyFileSync, existsSync, mkdirSync, readFileSync, renameSync, writeFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const [target] = process.argv.slice(2);
if (!target) {
  console.error("usage: node pkg-config/shape.mjs <path to the emitted package.json>");
  process.exit(2);
}
const here = dirname(fileURLToPath(import.meta.url));
const www = join(here, "..", "www");
const out = dirname(target);
const fields = JSON.parse(readFileSync(join(here, "package.fields.json"), "utf8"));

mkdirSync(join(out, "pkg"), { recursive: true });
for (const file of fields.files.filter((f) => f.startsWith("pkg/"))) {
  const emitted = join(out, file.slice("pkg/".length));
  if (existsSync(emitted)) renameSync(emitted, join(out, file));
  if (!existsSync(join(out, file))) throw new Error(`wasm-pack did not emit ${file}`);
}
for (const file of fields.files.filter((f) => !f.includes("/") && f !== "README.md")) {
  copyFileSync(join(www, file), join(out, file));
}
copyFileSync(join(here, "README.md"), join(out, "README.md"));

const emitted = JSON.parse(readFileSync(target, "utf8"));
writeFileSync(target, JSON.stringify({ ...emitted, ...fields }, null, 2) + "\n");
console.log(`shaped ${out}: ${fields.files.length} files; fields ${Object.keys(fields).join(", ")}`);

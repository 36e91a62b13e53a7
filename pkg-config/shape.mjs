// Builds the npm package in <out>/ from the playground as it is served: the page's modules at the
// top (every www/*.js but the site's own main.js, the stylesheet and the types), the wasm-bindgen
// glue and the .wasm in pkg/ (where worker.js imports them; the same bytes `make wasm` built for
// www/pkg), the pretrained laps agent in agents/ (the other agents are several MB each and stay
// on the site), the embedding guide as README.md, LICENSE, and package.json: the fields this
// folder owns (package.fields.json), the version from Cargo.toml and the list of files.
// Usage: node pkg-config/shape.mjs <out folder>
import { copyFileSync, existsSync, mkdirSync, readdirSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const [out] = process.argv.slice(2);
if (!out) {
  console.error("usage: node pkg-config/shape.mjs <out folder>");
  process.exit(2);
}
const here = dirname(fileURLToPath(import.meta.url));
const root = join(here, "..");
const www = join(root, "www");
const fields = JSON.parse(readFileSync(join(here, "package.fields.json"), "utf8"));
/** The agents the package ships (by index.json key). */
const SHIPPED_AGENTS = ["laps"];

rmSync(out, { recursive: true, force: true });
mkdirSync(join(out, "pkg"), { recursive: true });
mkdirSync(join(out, "agents"), { recursive: true });
const files = [];
const copy = (from, to) => {
  if (!existsSync(from)) throw new Error(`missing ${from} (run make wasm first)`);
  copyFileSync(from, join(out, to));
  files.push(to);
};

const site = new Set(["main.js"]);
for (const name of readdirSync(www).sort()) {
  if ((name.endsWith(".js") && !site.has(name)) || name === "style.css" || name.endsWith(".d.ts")) copy(join(www, name), name);
}
for (const name of ["ensemble_racer.js", "ensemble_racer_bg.wasm", "ensemble_racer.d.ts", "ensemble_racer_bg.wasm.d.ts"]) {
  copy(join(www, "pkg", name), `pkg/${name}`);
}
const index = JSON.parse(readFileSync(join(www, "agents", "index.json"), "utf8"));
index.agents = index.agents.filter((a) => SHIPPED_AGENTS.includes(a.key));
if (index.agents.length !== SHIPPED_AGENTS.length) throw new Error(`www/agents/index.json lacks one of ${SHIPPED_AGENTS}`);
for (const a of index.agents) {
  for (const file of [a.file, a.watch].filter(Boolean)) copy(join(www, "agents", file), `agents/${file}`);
}
writeFileSync(join(out, "agents", "index.json"), JSON.stringify(index, null, 2) + "\n");
files.push("agents/index.json");
copy(join(here, "README.md"), "README.md");
copy(join(root, "LICENSE"), "LICENSE");

const version = /^version\s*=\s*"([^"]+)"/m.exec(readFileSync(join(root, "Cargo.toml"), "utf8"))[1];
const pkg = { name: fields.name, version, ...fields, files };
writeFileSync(join(out, "package.json"), JSON.stringify(pkg, null, 2) + "\n");
console.log(`shaped ${out}: ${files.length} files, version ${version}`);

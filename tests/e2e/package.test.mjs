// The npm package (pkg-config/package.fields.json) lists every module the playground and its
// worker import, so that a module added to www/ cannot be left out of the published package.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { test } from "node:test";
import { ROOT } from "./harness.mjs";

test("the npm package ships every www/ module the playground and the worker import", () => {
  const { files } = JSON.parse(readFileSync(join(ROOT, "pkg-config", "package.fields.json"), "utf8"));
  const reached = new Set();
  const visit = (file) => {
    if (reached.has(file)) return;
    reached.add(file);
    const source = readFileSync(join(ROOT, "www", file), "utf8");
    for (const [, path] of source.matchAll(/(?:from|import) "\.\/([^"]+)"/g)) visit(path);
  };
  visit("playground.js");
  visit("worker.js");
  assert.ok(reached.has("protocol.js") && reached.has("pkg/ensemble_racer.js"), [...reached].join(", "));
  assert.deepEqual([...reached].filter((f) => !files.includes(f)), []);
});

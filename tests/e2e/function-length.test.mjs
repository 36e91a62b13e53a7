// The function-length lint (tools/function-length.mjs) on small fixtures: it fails on a long
// function, passes short ones, and counts nested functions, methods, arrows and Rust `impl`
// methods while leaving test code alone. No browser needed.
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { mkdirSync, mkdtempSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { after, test } from "node:test";
import { ROOT } from "./harness.mjs";
import { functionsIn, tooLong } from "../../tools/function-length.mjs";

const SCRIPT = join(ROOT, "tools", "function-length.mjs");
const dirs = [];
after(() => dirs.forEach((dir) => rmSync(dir, { recursive: true, force: true })));

/** A project tree with `files` ({ "www/a.js": text }) in a fresh temporary folder. */
function fixture(files) {
  const root = mkdtempSync(join(tmpdir(), "function-length-"));
  dirs.push(root);
  for (const [path, text] of Object.entries(files)) {
    mkdirSync(join(root, path, ".."), { recursive: true });
    writeFileSync(join(root, path), text);
  }
  return root;
}

/** Runs the script on `root`: { code, out }. */
function lint(root, max) {
  try {
    const out = execFileSync("node", [SCRIPT, "--root", root, ...(max ? ["--max", String(max)] : [])],
      { encoding: "utf8", stdio: ["ignore", "pipe", "pipe"] });
    return { code: 0, out };
  } catch (err) {
    return { code: err.status, out: err.stderr };
  }
}

const body = (lines, indent = "  ") => Array.from({ length: lines }, (_, k) => `${indent}x += ${k};`).join("\n");
const byName = (found) => Object.fromEntries(found.map((f) => [f.name, f]));

test("a function over the limit fails with its file:line; short ones pass", () => {
  const root = fixture({
    "www/short.js": `export function short() {\n${body(10)}\n}\n`,
    "www/long.js": `// a comment\n\nexport function long() {\n${body(130)}\n}\n`,
    "www/pkg/glue.js": `export function generated() {\n${body(500)}\n}\n`,
  });
  const { code, out } = lint(root);
  assert.equal(code, 1);
  assert.match(out, /www\/long\.js:3: long is 132 lines \(at most 120\)/);
  assert.doesNotMatch(out, /short|generated/);
  assert.equal(lint(fixture({ "www/short.js": `function short() {\n${body(118)}\n}\n` })).code, 0);
  assert.equal(lint(root, 200).code, 0);
});

test("nested functions, methods and arrows are counted, each on its own and inside their parent", () => {
  const text = [
    "export function outer(a) {",               // 1
    "  const s = `}${a ? `{` : '}'}` + /}/.source; // } in strings and regexes",
    "  function inner() {",                      // 3
    body(5, "    "),
    "  }",                                        // 9
    "  const arrow = async (x) => {",            // 10
    body(3, "    "),
    "  };",                                       // 14
    "  const table = {",
    "    [KEY.A](msg) {",                         // 16
    body(2, "      "),
    "    },",                                     // 19
    "    plain(x) { return x; },",               // 20
    "  };",
    "  if (a) { return s; }",
    "  return table;",
    "}",                                          // 24
    "class Thing {",
    "  get size() {",                             // 26
    "    return 1;",
    "  }",                                        // 28
    "}",
  ].join("\n");
  const found = byName(functionsIn(text, "js"));
  assert.deepEqual(Object.keys(found).sort(), ["[KEY.A]", "arrow", "inner", "outer", "plain", "size"]);
  assert.deepEqual([found.outer.line, found.outer.lines], [1, 24]);
  assert.deepEqual([found.inner.line, found.inner.lines], [3, 7]);
  assert.deepEqual([found.arrow.line, found.arrow.lines], [10, 5]);
  assert.deepEqual([found["[KEY.A]"].line, found["[KEY.A]"].lines], [16, 4]);
  assert.equal(found.plain.lines, 1);
  assert.deepEqual([found.size.line, found.size.lines], [26, 3]);
  // A long nested function is named itself, and makes its parent long too.
  const root = fixture({ "www/nested.js": `export function parent() {\n  function child() {\n${body(125, "    ")}\n  }\n}\n` });
  const { code, out } = lint(root);
  assert.equal(code, 1);
  assert.match(out, /www\/nested\.js:1: parent is 129 lines/);
  assert.match(out, /www\/nested\.js:2: child is 127 lines/);
});

test("Rust: impl and trait methods count, test code and strings do not", () => {
  const text = [
    "pub struct Car;",
    "impl Car {",
    "    /// Doc with a { brace.",
    "    pub fn step<'a>(&'a mut self, dt: f32) -> Result<(), String> {", // 4
    "        let c = '{';",
    '        let s = r#"}"#;',
    "        let t = \"}\\\"\";",
    "        Ok(())",
    "    }",                                                                  // 9
    "}",
    "trait Drive {",
    "    fn drive(&self);",
    "    fn honk(&self) -> u8 {",                                             // 13
    "        1",
    "    }",                                                                  // 15
    "}",
    "#[test]",
    "fn loose_test() {",
    body(200, "    "),
    "}",
    "#[cfg(test)]",
    "mod tests {",
    "    fn helper() {",
    body(200, "        "),
    "    }",
    "}",
  ].join("\n");
  const found = byName(functionsIn(text, "rs"));
  assert.deepEqual(Object.keys(found).sort(), ["honk", "step"]);
  assert.deepEqual([found.step.line, found.step.lines], [4, 6]);
  assert.deepEqual([found.honk.line, found.honk.lines], [13, 3]);

  const root = fixture({
    "src/lib.rs": `struct S;\nimpl S {\n    fn long(&self) {\n${body(121, "        ")}\n    }\n}\n`,
    "src/deep/tests.rs": `fn in_tests_file() {\n${body(300)}\n}\n`,
    "src/ok.rs": text,
  });
  const { code, out } = lint(root);
  assert.equal(code, 1);
  assert.match(out, /src\/lib\.rs:3: long is 123 lines/);
  assert.doesNotMatch(out, /in_tests_file|loose_test|: helper /);
});

test("the repository's own tree passes", () => {
  assert.deepEqual(tooLong(ROOT), []);
});

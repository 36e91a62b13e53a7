// Functions a reader can hold: fails, listing file:line, on any function longer than MAX_LINES
// lines in the page's modules (www/*.js; www/pkg is wasm-bindgen's glue) or the library
// (src/**/*.rs, without test code: `#[cfg(test)]` and `#[test]` items and tests.rs files).
// A function's length runs from the line of its head to the line of its closing brace, nested
// functions included; each nested function is counted on its own as well.
//
//   node tools/function-length.mjs [--max N] [--root DIR]
//
// No parser is needed for this: comments, strings, template literals, regular expressions and
// Rust's char and raw string literals are blanked out (newlines kept), and then the braces match.
import { readdirSync, readFileSync, statSync } from "node:fs";
import { dirname, join, relative } from "node:path";
import { fileURLToPath, pathToFileURL } from "node:url";

export const MAX_LINES = 120;

/** `text` with every comment, string and regex body replaced by spaces; newlines stay. */
export function blank(text, lang) {
  const out = text.split("");
  const wipe = (from, to) => {
    for (let k = from; k < to; k++) if (out[k] !== "\n") out[k] = " ";
  };
  // Each entry is a brace depth at which a JS template literal resumes (after `${ ... }`).
  const templates = [];
  let depth = 0;
  let i = 0;
  let last = ""; // the last significant character outside comments and strings, for regexes
  let lastWord = "";
  const n = text.length;
  const skipQuoted = (quote, from) => {
    let k = from + 1;
    while (k < n && text[k] !== quote) k += text[k] === "\\" ? 2 : 1;
    return k + 1;
  };
  const template = (from) => {
    // From just after a backtick or a closing `}` of `${`: to the end of the literal or the next `${`.
    let k = from;
    while (k < n && text[k] !== "`") {
      if (text[k] === "\\") k += 2;
      else if (text[k] === "$" && text[k + 1] === "{") {
        wipe(from, k);
        templates.push(depth);
        depth++;
        return k + 2;
      } else k++;
    }
    wipe(from, k);
    return k + 1;
  };
  while (i < n) {
    const c = text[i];
    const next = text[i + 1];
    if (c === "/" && next === "/") {
      const end = text.indexOf("\n", i);
      const stop = end < 0 ? n : end;
      wipe(i, stop);
      i = stop;
    } else if (c === "/" && next === "*") {
      // Rust's block comments nest; JavaScript's do not.
      let k = i + 2;
      let open = 1;
      while (k < n && open) {
        if (text[k] === "*" && text[k + 1] === "/") { open--; k += 2; }
        else if (lang === "rs" && text[k] === "/" && text[k + 1] === "*") { open++; k += 2; }
        else k++;
      }
      wipe(i, k);
      i = k;
    } else if (c === '"' || (lang === "js" && c === "'")) {
      const k = skipQuoted(c, i);
      wipe(i + 1, k - 1);
      i = k;
      last = c;
    } else if (lang === "rs" && c === "r" && /^r#*"/.test(text.slice(i, i + 80)) && !/[\w]/.test(text[i - 1] ?? "")) {
      const hashes = /^r(#*)"/.exec(text.slice(i, i + 80))[1];
      const close = `"${hashes}`;
      const start = i + 2 + hashes.length;
      const end = text.indexOf(close, start);
      const stop = end < 0 ? n : end;
      wipe(start, stop);
      i = stop + close.length;
      last = '"';
    } else if (lang === "rs" && c === "'") {
      // A char literal ('a', '\n', '\u{1F600}', '{') or a lifetime ('a, 'static).
      const m = /^'(\\(u\{[0-9a-fA-F]+\}|x[0-9a-fA-F]{2}|.)|[^\\'])'/su.exec(text.slice(i, i + 16));
      if (m) {
        wipe(i + 1, i + m[0].length - 1);
        i += m[0].length;
        last = "'";
      } else i++;
    } else if (lang === "js" && c === "`") {
      i = template(i + 1);
      last = "`";
    } else if (lang === "js" && c === "/" && regexMayStart(last, lastWord)) {
      let k = i + 1;
      let inClass = false;
      while (k < n && text[k] !== "\n" && (inClass || text[k] !== "/")) {
        if (text[k] === "\\") k++;
        else if (text[k] === "[") inClass = true;
        else if (text[k] === "]") inClass = false;
        k++;
      }
      wipe(i + 1, k);
      i = k + 1;
      last = "/";
    } else {
      if (c === "{") depth++;
      else if (c === "}") {
        depth--;
        if (templates.length && templates[templates.length - 1] === depth) {
          templates.pop();
          i = template(i + 1);
          last = "`";
          continue;
        }
      }
      if (/\w/.test(c)) {
        let k = i;
        while (k < n && /[\w$]/.test(text[k])) k++;
        lastWord = text.slice(i, k);
        last = "a";
        i = k;
        continue;
      }
      if (!/\s/.test(c)) {
        last = c;
        lastWord = "";
      }
      i++;
    }
  }
  return out.join("");
}

function regexMayStart(last, lastWord) {
  if (last === "a") return ["return", "typeof", "case", "in", "of", "new", "delete", "void", "throw", "yield", "await"].includes(lastWord);
  return last === "" || "(,=:[!&|?{};+-*%<>~^".includes(last);
}

/** The index of the bracket that closes the one at `open` in blanked text, or -1. */
function closing(code, open) {
  const pairs = { "(": ")", "[": "]", "{": "}" };
  const stack = [];
  for (let k = open; k < code.length; k++) {
    const c = code[k];
    if (pairs[c]) stack.push(pairs[c]);
    else if (c === ")" || c === "]" || c === "}") {
      if (stack.pop() !== c) return -1;
      if (!stack.length) return k;
    }
  }
  return -1;
}

const lineAt = (code, index) => {
  let line = 1;
  for (let k = 0; k < index; k++) if (code[k] === "\n") line++;
  return line;
};

const JS_NOT_METHODS = new Set(["if", "for", "while", "switch", "catch", "with", "function", "return", "do", "else"]);

/** Every function of a JavaScript source: [{ name, line, lines }]. */
function jsFunctions(code) {
  const found = [];
  const add = (name, headAt, bodyAt) => {
    const end = closing(code, bodyAt);
    if (end < 0) return;
    const line = lineAt(code, headAt);
    found.push({ name, line, lines: lineAt(code, end) - line + 1 });
  };
  const nextBrace = (from) => {
    const m = /^\s*\{/.exec(code.slice(from));
    return m ? from + m[0].length - 1 : -1;
  };
  // function declarations and expressions
  for (const m of code.matchAll(/\bfunction\b\s*\*?\s*([\w$]*)\s*\(/g)) {
    const close = closing(code, m.index + m[0].length - 1);
    const body = close < 0 ? -1 : nextBrace(close + 1);
    if (body >= 0) add(m[1] || "<function>", m.index, body);
  }
  // methods in classes and object literals: `name(…) {`, `async name(…) {`, `[KEY](…) {`, get/set
  for (const m of code.matchAll(/(?<=^|[{,;\n])[ \t]*(?:(?:async|static|get|set)\s+)*\*?\s*([\w$]+|\[[^\]\n]+\])\s*\(/g)) {
    const name = m[1];
    if (JS_NOT_METHODS.has(name)) continue;
    const close = closing(code, m.index + m[0].length - 1);
    const body = close < 0 ? -1 : nextBrace(close + 1);
    if (body >= 0) add(name, m.index + m[0].indexOf(name), body);
  }
  // arrow functions with a block body
  for (const m of code.matchAll(/=>\s*\{/g)) {
    const before = code.slice(Math.max(0, m.index - 400), m.index);
    const named = /([\w$]+)\s*[:=]\s*(?:async\s*)?(?:\([^()]*\)|[\w$]+)\s*$/.exec(before);
    const headAt = named ? m.index - before.length + named.index : m.index;
    add(named ? named[1] : "<arrow>", headAt, m.index + m[0].length - 1);
  }
  return found;
}

/** Every function of a Rust source outside test code: [{ name, line, lines }]. */
function rsFunctions(code) {
  // Test items go first: `#[cfg(test)]` or `#[test]` and the item after it, up to its block or `;`.
  let kept = code;
  for (const m of code.matchAll(/#\[\s*(?:cfg\s*\(\s*test\s*\)|test)\s*\]/g)) {
    let k = m.index + m[0].length;
    while (k < code.length && code[k] !== "{" && code[k] !== ";") k++;
    const end = code[k] === "{" ? closing(code, k) : k;
    if (end < 0) continue;
    kept = kept.slice(0, m.index) + kept.slice(m.index, end + 1).replace(/[^\n]/g, " ") + kept.slice(end + 1);
  }
  const found = [];
  for (const m of kept.matchAll(/\bfn\s+([\w]+)/g)) {
    // The body is the first `{` outside the signature's brackets; a `;` first means no body.
    let k = m.index + m[0].length;
    let open = 0;
    while (k < kept.length) {
      const c = kept[k];
      if (c === "(" || c === "[" || c === "<") open++;
      else if (c === ")" || c === "]" || (c === ">" && kept[k - 1] !== "-")) open--;
      else if (open <= 0 && (c === "{" || c === ";")) break;
      k++;
    }
    if (kept[k] !== "{") continue;
    const end = closing(kept, k);
    if (end < 0) continue;
    const line = lineAt(kept, m.index);
    found.push({ name: m[1], line, lines: lineAt(kept, end) - line + 1 });
  }
  return found;
}

/** The functions of one source file, `lang` "js" or "rs". */
export function functionsIn(text, lang) {
  const code = blank(text, lang);
  return lang === "js" ? jsFunctions(code) : rsFunctions(code);
}

/** The files the check reads under `root`: www/*.js and src/**\/*.rs other than tests.rs. */
export function sourceFiles(root) {
  const files = [];
  const www = join(root, "www");
  for (const name of safeList(www).sort()) {
    if (name.endsWith(".js") && statSync(join(www, name)).isFile()) files.push(join(www, name));
  }
  const walk = (dir) => {
    for (const name of safeList(dir).sort()) {
      const path = join(dir, name);
      if (statSync(path).isDirectory()) walk(path);
      else if (name.endsWith(".rs") && name !== "tests.rs") files.push(path);
    }
  };
  walk(join(root, "src"));
  return files;
}

function safeList(dir) {
  try {
    return readdirSync(dir);
  } catch {
    return [];
  }
}

/** Every function over `max` lines under `root`: [{ file, line, name, lines }], file relative to root. */
export function tooLong(root, max = MAX_LINES) {
  const long = [];
  for (const file of sourceFiles(root)) {
    const lang = file.endsWith(".rs") ? "rs" : "js";
    for (const f of functionsIn(readFileSync(file, "utf8"), lang)) {
      if (f.lines > max) long.push({ file: relative(root, file), ...f });
    }
  }
  return long;
}

function main(argv) {
  let max = MAX_LINES;
  let root = join(dirname(fileURLToPath(import.meta.url)), "..");
  for (let k = 0; k < argv.length; k++) {
    if (argv[k] === "--max") max = Number(argv[++k]);
    else if (argv[k] === "--root") root = argv[++k];
    else {
      console.error(`function-length: unknown argument ${argv[k]}\nusage: node tools/function-length.mjs [--max N] [--root DIR]`);
      return 2;
    }
  }
  if (!Number.isInteger(max) || max < 1) {
    console.error("function-length: --max must be a positive whole number");
    return 2;
  }
  const long = tooLong(root, max);
  for (const f of long) console.error(`${f.file}:${f.line}: ${f.name} is ${f.lines} lines (at most ${max})`);
  if (long.length) {
    console.error(`function-length: ${long.length} function(s) over ${max} lines; split them into named helpers`);
    return 1;
  }
  return 0;
}

if (import.meta.url === pathToFileURL(process.argv[1] ?? "").href) process.exitCode = main(process.argv.slice(2));

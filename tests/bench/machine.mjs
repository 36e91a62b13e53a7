// The machine a benchmark ran on, as every committed benchmark output names it: the CPU's model,
// its logical cores, the vector extensions the kernels choose between (x86-64 flags from
// /proc/cpuinfo on Linux; absent elsewhere) and node's version.
import { readFileSync } from "node:fs";
import { cpus } from "node:os";

const FLAGS = ["sse4_2", "avx2", "fma", "avx512f"];

export function machine() {
  let flags = null;
  try {
    const line = readFileSync("/proc/cpuinfo", "utf8").split("\n").find((l) => l.startsWith("flags"));
    const have = new Set((line ?? "").split(":")[1]?.trim().split(/\s+/) ?? []);
    flags = Object.fromEntries(FLAGS.map((f) => [f, have.has(f)]));
  } catch {
    // Not Linux: the flags stay unknown rather than guessed.
  }
  return { cpu: cpus()[0]?.model ?? "?", cores: cpus().length, flags, node: process.version };
}

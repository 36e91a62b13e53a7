"""The machine a benchmark ran on, as every committed benchmark output of python/ names it."""

import os
import platform


def machine():
    """The CPU's model, its logical cores and the vector extensions the kernels choose between
    (from /proc/cpuinfo on Linux), and Python's version."""
    model, flags = platform.processor() or "?", None
    try:
        with open("/proc/cpuinfo") as f:
            lines = f.read().splitlines()
        model = next((l.split(":", 1)[1].strip() for l in lines if l.startswith("model name")), model)
        have = set(next((l.split(":", 1)[1].split() for l in lines if l.startswith("flags")), []))
        flags = {f: f in have for f in ("sse4_2", "avx2", "fma", "avx512f")}
    except OSError:
        pass
    return {"cpu": model, "cores": os.cpu_count(), "flags": flags, "python": platform.python_version()}

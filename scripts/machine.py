"""The machine a benchmark ran on, named with its figures (timings compare only within one
machine and one session). Imported by scripts/gym-bench.py and scripts/multi-bench.py."""

import platform


def cpu():
    """The CPU's model name (Linux's /proc/cpuinfo, else what the platform says)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"

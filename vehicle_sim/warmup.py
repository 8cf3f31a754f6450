"""Fill numba's on-disk kernel cache in a child process.

The first run on a fresh install compiles the physics, filter and control
kernels, which takes tens of seconds and holds the interpreter lock: a
heartbeat thread in the same process would fall silent and MAVSDK would drop
the vehicle. Compiling in a child process instead leaves the parent free to
heartbeat; the parent then loads the cached kernels in a fraction of that time.

Run as ``python -m vehicle_sim.warmup`` it flies a short closed loop, which
calls every kernel a flight uses (time and measurement updates, control,
mixer, sensors).
"""

from __future__ import annotations

import subprocess
import sys

#: Simulated time the warm-up flies, s: long enough to align, take off and fuse every sensor.
WARMUP_DURATION_S = 12.0


def warm_kernel_cache(timeout_s: float = 600.0) -> str | None:
    """Compile (or load) every kernel in a child process and wait for it.

    Returns:
        None on success, else a one-line reason (the caller then compiles in-process).
    """
    try:
        done = subprocess.run(
            [sys.executable, "-m", "vehicle_sim.warmup"],
            capture_output=True,
            text=True,
            timeout=timeout_s,
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"kernel warm-up did not finish: {exc}"
    if done.returncode != 0:
        lines = (done.stderr or done.stdout).strip().splitlines()
        return f"kernel warm-up failed: {lines[-1] if lines else f'exit {done.returncode}'}"
    return None


def _fly() -> None:
    from vehicle_sim.simulate import simulate

    simulate(duration_s=WARMUP_DURATION_S, seed=0, log_rate_hz=1.0)


if __name__ == "__main__":
    _fly()

"""Ctrl-C during a long extension call: felt within a moment, not when the batch ends
(docs/bad-input.md). A subprocess starts the call and is sent SIGINT half a second later; it must
raise KeyboardInterrupt soon after, leave no thread computing and no memory behind, and compute
right afterwards. The bounds are generous: this is behaviour, not a benchmark."""

import json
import os
import select
import signal
import subprocess
import sys
import textwrap
import time

import pytest

CHILD = """
import json, os, signal, sys, time, tracemalloc
import numpy as np
import quadgen

# Ctrl-C as an interactive Python has it, even where the suite runs as a background job (whose
# shell makes its commands, and their children, ignore SIGINT).
signal.signal(signal.SIGINT, signal.default_int_handler)

model = quadgen.load(airframe="x")  # the crazyflie preset's airframe
P = quadgen.Params.preset("crazyflie")
hover = model.hover_input(P)
rng = np.random.default_rng(3)
X, U = rng.normal(size=(100, 12)) * 0.1, rng.normal(size=(100, 4)) * 0.001 + hover
before = model.step(X, U, 0.01, P), model.rollout(X[:30], U[:20], 0.01, P)


def threads():
    return len(os.listdir("/proc/self/task"))


def seconds_per(call, count):
    start = time.perf_counter()
    call(count)
    return (time.perf_counter() - start) / count


# Sized to run about 5 s uninterrupted on this machine, whatever its speed.
if sys.argv[1] == "rollout":  # one vehicle: the calling thread alone, looking between steps
    per = seconds_per(lambda t: model.rollout(X[0], np.tile(hover, (t, 1)), 1e-4, P), 100_000)
    schedule = np.tile(hover, (int(min(5 / per, 2e7)), 1))
    long_call = lambda: model.rollout(X[0], schedule, 1e-4, P)
elif sys.argv[1] == "closed_loop":  # one vehicle's closed loop: the controller and saturation in the loop
    from quadgen import control
    design = control.lqr(model, P)
    per = seconds_per(lambda t: model.closed_loop(X[0], design, 1e-4, P, t), 100_000)
    steps = int(min(5 / per, 1e7))
    long_call = lambda: model.closed_loop(X[0], design, 1e-4, P, steps)
elif sys.argv[1] == "flight_metrics":  # a study's chunk: vehicles flown and reduced by the pool's workers
    from quadgen import control
    design = control.lqr(model, P)
    vehicles = np.zeros((64, 12))
    per = seconds_per(lambda t: model.flight_metrics(vehicles, design, 1e-4, P, t, 0.01), 20_000)
    steps = int(min(5 / per, 1e7))
    long_call = lambda: model.flight_metrics(vehicles, design, 1e-4, P, steps, 0.01)
else:  # step on a huge batch: the pool's workers too
    per = seconds_per(lambda n: model.step(np.zeros((n, 12)), hover, 0.01, P), 1_000_000)
    states = np.zeros((int(min(5 / per, 6e7)), 12))  # pages of zeros: read, they take no memory
    long_call = lambda: model.step(states, hover, 0.01, P)

tracemalloc.start()  # NumPy's arrays and the extension's PyMem buffers report to it
held = tracemalloc.get_traced_memory()[0]
threads_before = None
for _ in range(3):
    print("start", flush=True)
    try:
        long_call()
        print("finished", flush=True)
        sys.exit(1)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
    threads_before = threads_before or threads()
leaked = tracemalloc.get_traced_memory()[0] - held
cpu = time.process_time()
time.sleep(0.5)
after = model.step(X, U, 0.01, P), model.rollout(X[:30], U[:20], 0.01, P)
reference = quadgen.load("numpy", airframe="x")
print(json.dumps({
    "cpu_seconds_while_idle": time.process_time() - cpu,
    "threads": [threads_before, threads()],
    "leaked_mb": leaked / 2**20,
    "same_as_before": all(np.array_equal(a, b) for a, b in zip(before, after)),
    "numpy_agrees": bool(np.allclose(after[0], reference.step(X, U, 0.01, P), rtol=1e-12, atol=1e-12)),
}), flush=True)
"""


class Lines:
    """A pipe's lines as they come, each waited for at most `timeout` seconds (None: none came)."""

    def __init__(self, pipe):
        self.fd, self.pending = pipe.fileno(), b""

    def next(self, timeout):
        end = time.monotonic() + timeout
        while b"\n" not in self.pending:
            ready, _, _ = select.select([self.fd], [], [], max(0.0, end - time.monotonic()))
            chunk = os.read(self.fd, 65536) if ready else b""
            if not chunk:
                return None
            self.pending += chunk
        line, self.pending = self.pending.split(b"\n", 1)
        return line.decode()


@pytest.mark.parametrize("call", ["rollout", "closed_loop", "flight_metrics", "step"])
def test_ctrl_c_stops_a_long_call_at_once(call):
    process = subprocess.Popen([sys.executable, "-c", textwrap.dedent(CHILD), call], stdout=subprocess.PIPE)
    lines = Lines(process.stdout)
    try:
        delays = []
        for _ in range(3):
            assert lines.next(120) == "start"
            time.sleep(0.5)
            sent = time.monotonic()
            process.send_signal(signal.SIGINT)
            assert lines.next(10) == "interrupted"  # "finished" would be the whole batch
            delays.append(time.monotonic() - sent)
        result = json.loads(lines.next(60))
        assert process.wait(60) == 0
    finally:
        if process.poll() is None:
            process.kill()
        process.wait()
    print(f"{call}: KeyboardInterrupt {', '.join(f'{d:.3f}' for d in delays)} s after SIGINT")
    assert max(delays) < 1.5, delays
    assert result["cpu_seconds_while_idle"] < 0.2, result  # no thread still computing
    assert result["threads"][1] == result["threads"][0], result  # the pool's workers, no more
    assert result["leaked_mb"] < 1, result  # the results of the stopped calls were freed
    assert result["same_as_before"] and result["numpy_agrees"], result

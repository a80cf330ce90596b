"""fork() after the extension's thread pool ran: every child computes exactly what the parent
computed, none hangs, none crashes (docs/bad-input.md). Each scenario runs in a subprocess with a
timeout, and each child has its own deadline: a hung child is killed and counted, not waited for."""

import json
import subprocess
import sys
import textwrap

import pytest

# The parent: a large batch through the pool, its results the reference; `child_work()` returns
# whether a child's own large batches (a step and a rollout, through the child's own pool) equal it.
COMMON = """
import json, os, signal, sys, threading, time
import numpy as np
import quadgen

model = quadgen.load(airframe="x")  # the crazyflie preset's airframe
P = quadgen.Params.preset("crazyflie")
rng = np.random.default_rng(5)
N = 300_000
X = rng.normal(size=(N, 12)) * 0.3
U = rng.normal(size=(N, 4)) * 0.01 + model.hover_input(P)
VEHICLES, STEPS = 64, 40
schedule = np.tile(model.hover_input(P), (STEPS, 1)) * 1.05
reference = model.step(X, U, 0.01, P)  # the pool's workers start here
reference_rollout = model.rollout(X[:VEHICLES], schedule, 0.01, P)


def child_work():
    return (np.array_equal(model.step(X, U, 0.01, P), reference)
            and np.array_equal(model.rollout(X[:VEHICLES], schedule, 0.01, P), reference_rollout))


def in_child():
    # a forked child's whole life: it never returns into the parent's code
    try:
        code = 0 if child_work() else 1
    except BaseException:
        code = 2
    os._exit(code)


def outcome(status):
    if os.WIFEXITED(status):
        return {0: "correct", 1: "wrong"}.get(os.WEXITSTATUS(status), "failed")
    return "crashed"


def wait(pid, deadline=120.0):
    \"\"\"The child's outcome; a child still running after `deadline` seconds is killed: hung.\"\"\"
    end = time.monotonic() + deadline
    while time.monotonic() < end:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return outcome(status)
        time.sleep(0.005)
    os.kill(pid, signal.SIGKILL)
    os.waitpid(pid, 0)
    return "hung"


def report(outcomes, **more):
    print(json.dumps({"outcomes": {k: outcomes.count(k) for k in set(outcomes)}, **more}))
"""


def run(script: str, timeout: float = 600) -> dict:
    done = subprocess.run([sys.executable, "-c", COMMON + textwrap.dedent(script)], capture_output=True, text=True,
                          timeout=timeout)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.splitlines()[-1])


def test_children_forked_with_os_fork_after_the_pool_ran_compute_correctly():
    result = run("""
        outcomes = []
        for wave in range(10):  # five children at a time, forked one after the other
            pids = []
            for _ in range(5):
                pid = os.fork()
                if pid == 0:
                    in_child()
                pids.append(pid)
            outcomes += [wait(pid) for pid in pids]
        report(outcomes, parent_still_right=child_work())
    """)
    assert result == {"outcomes": {"correct": 50}, "parent_still_right": True}


def test_children_of_multiprocessing_fork_after_the_pool_ran_compute_correctly():
    result = run("""
        import multiprocessing

        def main():
            context = multiprocessing.get_context("fork")  # the default differs between Python versions
            outcomes = []
            for wave in range(10):
                children = [context.Process(target=in_child) for _ in range(5)]
                for child in children:
                    child.start()
                for child in children:
                    child.join(120)
                    if child.exitcode is None:
                        child.kill()
                        child.join()
                        outcomes.append("hung")
                    else:
                        outcomes.append({0: "correct", 1: "wrong"}.get(child.exitcode, "crashed" if child.exitcode < 0 else "failed"))
            report(outcomes, parent_still_right=child_work())

        main()
    """)
    assert result == {"outcomes": {"correct": 50}, "parent_still_right": True}


@pytest.mark.parametrize("forker", ["main thread", "other thread"])
def test_a_child_forked_while_another_thread_is_in_a_batch_computes_correctly(forker):
    """One thread runs large batches back to back (checking each) while the other forks: the
    child has none of the busy thread, nor its half-done batch, and its pool starts afresh."""
    result = run(f"""
        forker_is_main = {forker == "main thread"!r}
        in_batch = threading.Event()
        stop = threading.Event()
        checks = []

        def batches():
            while not stop.is_set():
                in_batch.set()
                checks.append(np.array_equal(model.step(X, U, 0.01, P), reference))
                in_batch.clear()

        def fork_children(outcomes, during):
            for _ in range(20):
                time.sleep(0.01)
                during.append(in_batch.is_set())
                pid = os.fork()
                if pid == 0:
                    in_child()
                outcomes.append(wait(pid))

        outcomes, during = [], []
        if forker_is_main:
            busy = threading.Thread(target=batches)
            busy.start()
            fork_children(outcomes, during)
            stop.set()
            busy.join()
        else:
            forking = threading.Thread(target=fork_children, args=(outcomes, during))
            forking.start()
            while forking.is_alive():
                in_batch.set()
                checks.append(np.array_equal(model.step(X, U, 0.01, P), reference))
                in_batch.clear()
            forking.join()
        report(outcomes, forked_during_a_batch=sum(during), parent_batches_right=all(checks) and len(checks) > 0)
    """)
    assert result["outcomes"] == {"correct": 20}
    assert result["parent_batches_right"]
    assert result["forked_during_a_batch"] >= 10, result  # the batch takes most of the busy thread's time


def test_a_signal_handler_that_forks_during_a_batch():
    """The one fork that can split a batch: a Python signal handler, run between tiles by the
    batch's own thread. The parent's result is right; the child, which lacks the workers that
    computed part of it, gets a RuntimeError, not a result with rows never computed."""
    result = run("""
        import quadgen._ext_plus

        quadgen._ext_plus.threads(2)  # the pool, whatever the CPUs
        forked = []
        signal.signal(signal.SIGALRM, lambda signum, frame: forked.append(os.fork()))
        x = np.zeros((1_500_000, 12))  # pages of zeros: read, they take no memory
        u = model.hover_input(P)
        expected = model.step(x, u, 0.01, P)
        signal.setitimer(signal.ITIMER_REAL, 0.01)  # handled at the batch's first look, after 50 ms
        try:
            got, error = model.step(x, u, 0.01, P), None
        except RuntimeError as raised:
            got, error = None, str(raised)
        if forked == [0]:
            os._exit(3 if error and "step: a signal handler forked the process during this call" in error else 4)
        _, status = os.waitpid(forked[0], 0)
        print(json.dumps({"parent_right": error is None and np.array_equal(got, expected),
                          "child_exit": os.WEXITSTATUS(status) if os.WIFEXITED(status) else -os.WTERMSIG(status)}))
    """)
    assert result == {"parent_right": True, "child_exit": 3}  # 3: the child's RuntimeError named the fork

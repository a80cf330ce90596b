"""The benchmark at tiny sizes: every path runs and the page it writes (`make bench`: docs/bench.md)
is whole, so `make bench` cannot rot. No speed is asserted (these machines are shared and noisy)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

import markdown_blocks

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_tiny_benchmark_runs_every_path_and_writes_its_page(tmp_path):
    page = tmp_path / "bench.md"
    page.write_text("the last run's page, replaced whole")
    done = subprocess.run([sys.executable, str(ROOT / "bench/run.py"), "--tiny", "--out", str(page)],
                          capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout == "" and sorted(p.name for p in tmp_path.iterdir()) == ["bench.md"]
    text = page.read_text()
    assert re.match(r"<!-- The output of `make bench` \(bench/run.py --tiny --out \S+\) on \d{4}-\d\d-\d\d, \d+ cores, "
                    r"load average \d+\.\d before, \d+\.\d after: .* -->\n# quadgen benchmark", text)
    # The tables as the README's figures are read from them (tests/test_docs.py).
    tables = markdown_blocks.tables(page)
    assert [row["work"] for row in tables[0][:2]] == ["f", "f"] and tables[0][1]["N"] == "10"
    assert float(tables[0][1]["CasADi map→C"].split()[0]) > 0
    table = [line for line in text.splitlines() if line.startswith("| ")]
    assert table[0].split(" | ")[2:8] == ["quadgen", "quadgen numpy", "CasADi SX", "CasADi map→C", "lambdify", "numba"]
    rows = {tuple(cells.strip() for cells in line.split("|")[1:3]): line for line in table[2:]}
    for work in ("f", "A+B", "step"):
        for n in ("1", "10"):
            cells = rows[(work, n)].split("|")[3:9]
            assert all(re.match(r"\s*\d+\.\d", c) for c in cells), rows[(work, n)]
    assert any("C library, from C" in line for line in table)
    # The JAX table: jit-compiled float64 (the kernels, and XLA's code), float32 and load("jax") beside the extension.
    jax_head = next(line for line in table if "JAX float64" in line)
    assert [c.strip(" |") for c in jax_head.split(" | ")[2:]] == ["quadgen", "JAX float64", "JAX float64, XLA", "JAX float32",
                                                                "load('jax')"]
    for work in ("f (jit)", "step (jit)"):
        cells = rows[(work, "10")].split("|")[3:8]
        assert all(re.match(r"\s*\d+\.\d", c) for c in cells), rows[(work, "10")]
    assert any(line.startswith("| rollout (lax.scan), 3 vehicles × 4 steps") for line in table)
    assert "Compilation, the last of each" in text
    assert "2 threads:" in text
    # The studies: the kernel's rate per core, a whole study here and on Dask, a chunk's cost to the scheduler.
    for row in ("flight_metrics, 1 thread", "study, in this process, 1 thread", "study, Dask, 2 workers"):
        line = next(line for line in table if line.startswith(f"| {row}"))
        assert float(line.split("|")[2]) > 0, line
    assert re.search(r"Two workers against one: \d+\.\d+×\. A chunk costs the scheduler \d+\.\d+ ms", text)
    # A table per instruction-set clone the CPU runs, the baseline always among them, every work in it.
    assert re.search(r"the default build runs its (x86-64-v4|x86-64-v3|baseline) clone", text)
    clone_tables, one_core = text.split("## Instruction-set clones")[1].split("\n## ")[0].split(
        "### Each clone on one core")
    assert "### baseline" in clone_tables
    for work in ("f", "step", "A+B", "step_jacobians", "rollout", "closed loop"):
        assert clone_tables.count(f"\n| {work} |") == clone_tables.count("### "), work
    # Each clone's f and step on one core, beside CasADi's map→C and the fresh-result limit.
    clones_run = clone_tables.count("### ")
    for work in ("f", "step"):
        cells = [line.split("|")[3:8] for line in one_core.splitlines() if line.startswith(f"| {work} |")]
        assert len(cells) == clones_run and all(float(c) > 0 for row in cells for c in (row[0], row[1], row[3])), cells
    # The attitude integration: every scheme on both motions.
    schemes = [line.split("|")[1:3] for line in text.split("## Attitude integration")[1].splitlines()
               if line.startswith("| ") and "---" not in line][1:]
    assert len(schemes) == 10 and schemes[0][0].strip().startswith("x_full's generated step") and {motion.strip() for _, motion in schemes} == {"constant rate", "precession"}
    threads = text.split("## Threads: two against one")[1].split("\n## ")[0]
    assert [line.split("|")[1:3] for line in threads.splitlines() if re.match(r"\| (f|step) \|", line)] == [
        [f" {work} ", f" {n} "] for work in ("f", "step") for n in ("1e+00", "1e+01")]

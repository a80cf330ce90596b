"""The Dask cluster a study flies on: a LocalCluster of N worker processes, or an existing
scheduler's, its address checked and the scheduler reached within a timeout (a setting:
QUADGEN_SCHEDULER_TIMEOUT) before anything flies, so that a wrong or unreachable address is one
line, not a wait for ever or a traceback."""

from __future__ import annotations

import math
import os

from quadgen import ctrl_c
from quadgen.study.spec import StudyError
from quadgen.userfiles import printable

SCHEDULER_TIMEOUT = "QUADGEN_SCHEDULER_TIMEOUT"  # seconds to reach a --scheduler in


def cluster_client(workers: int | None = None, scheduler: str | None = None):
    """(client, cluster): a Client of the scheduler at `scheduler` (`reach` it first), or of a new
    LocalCluster of `workers` processes, one thread each (cluster None for an existing scheduler)."""
    _require()
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        return Client(scheduler, timeout=_timeout()), None
    with ctrl_c.held() as pressed:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    if pressed:
        close(client, cluster)
        raise KeyboardInterrupt
    return client, cluster


def close(client, cluster) -> None:
    """Close the client and the cluster (either may be None); a Ctrl-C meanwhile is raised after."""
    with ctrl_c.held() as pressed:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    if pressed:
        raise KeyboardInterrupt


def reach(scheduler: str) -> None:
    """Nothing if `scheduler` is the address of a Dask scheduler that answers within
    QUADGEN_SCHEDULER_TIMEOUT seconds (default 10); else a StudyError saying what is wrong."""
    _require()
    _reach(_address(scheduler), _timeout())


def _require() -> None:
    try:
        import distributed  # noqa: F401
    except ModuleNotFoundError:
        raise StudyError("--workers and --scheduler need Dask: pip install 'quadgen[study]'") from None


def _timeout() -> float:
    text = os.environ.get(SCHEDULER_TIMEOUT, "10")
    try:
        seconds = float(text)
    except ValueError:
        seconds = math.nan
    if not 0 < seconds < math.inf:
        raise StudyError(f"{SCHEDULER_TIMEOUT}: expected a number of seconds > 0, got {printable(text)}")
    return seconds


def _address(scheduler: str) -> str:
    """The scheduler's address, PROTOCOL://HOST:PORT or HOST:PORT (tcp), of a protocol that reaches
    another process; else a StudyError saying what is wrong with it."""
    from distributed.comm import registry
    from distributed.comm.addressing import parse_address, parse_host_port

    where = f"--scheduler {printable(scheduler)}"
    protocols = sorted(set(registry.backends) - {"inproc"})
    expected = f"expected PROTOCOL://HOST:PORT (e.g. tcp://10.0.0.1:8786), PROTOCOL one of {', '.join(protocols)}"
    protocol, location = parse_address(scheduler)
    if protocol == "inproc":
        raise StudyError(f"{where}: an inproc address names a scheduler inside one process, which a study's "
                         f"process cannot reach; {expected}")
    try:
        host, _ = parse_host_port(location)
    except ValueError as error:  # no port
        raise StudyError(f"{where}: {expected}; {error}") from None
    if protocol not in protocols or not host:
        raise StudyError(f"{where}: {expected}")
    return scheduler


def _reach(scheduler: str, timeout: float) -> None:
    """Open a connection to the scheduler and shake hands, within `timeout` seconds in all (Dask's
    own connect waits for ever on a listener that never answers); else a StudyError."""
    import asyncio

    from distributed.comm import connect

    async def shake_hands():
        comm = await asyncio.wait_for(connect(scheduler, timeout=timeout), timeout)
        await comm.close()

    where = f"--scheduler {printable(scheduler)}"
    try:
        asyncio.run(shake_hands())
    except (OSError, TimeoutError):
        raise StudyError(f"{where}: no Dask scheduler answered within {timeout:g} s ({SCHEDULER_TIMEOUT}); start one "
                         "there, check the address, or fly on --workers N") from None
    except Exception as error:  # what answered speaks another protocol: its bytes misread as Dask's
        raise StudyError(f"{where}: what answered is not a Dask scheduler ({type(error).__name__}); check the "
                         "address") from None

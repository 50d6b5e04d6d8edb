"""The local Dask cluster is closed to other processes on the host (issue 26, point 7): it speaks
TLS with credentials made for the run, so a client without them (plain TCP, or TLS with other
credentials) cannot connect and run code in its workers (on main, one connected over TCP and
ran code through client.run)."""

import pytest

pytest.importorskip("distributed")
pytest.importorskip("cryptography")

from distributed import Client
from distributed.security import Security

from hpam_core.infra.executors import open_executor


def _square(x):
    return x * x


def test_the_local_cluster_refuses_clients_without_its_credentials():
    with open_executor("dask", workers=1) as ex:
        assert ex.submit(_square, 7).result() == 49  # the run's own client works
        addr = ex.client.scheduler.address
        assert addr.startswith("tls://127.0.0.1:")
        for outsider in (addr.replace("tls://", "tcp://"), addr):
            kw = {} if outsider.startswith("tcp") else {"security": Security.temporary()}
            with pytest.raises((OSError, TimeoutError)):
                c = Client(outsider, timeout="3s", **kw)
                try:  # reached only if it connected: the hole the issue found
                    c.run(_square, 3)
                finally:
                    c.close()

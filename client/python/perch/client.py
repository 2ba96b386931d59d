"""The distributed service from Python: :class:`Client`."""

import os
import time

from . import _perch
from .envelopes import Envelope, load_sweep


class Client:
    """A client of a running ``perch-coordinator``.

    Without ``url`` it talks to the coordinator over **Cyclone DDS**, exactly as ``perch
    submit``, ``perch status``, ``perch envelope ID``, ``perch cancel`` and ``perch
    workers`` do (the same C++ client, ``service/client``; PROTOCOL.md). With ``url``
    (``perch.Client("http://127.0.0.1:8080", token_file="perch.sqlite.api-token")``) it
    returns a :class:`perch.rest_client.RestClient` over the coordinator's REST API
    (service/api/API.md): the same methods, plus ``events()``, the live change feed.

    Args:
        url: the REST API's base URL, or None for DDS.
        token, token_file: the API's bearer token (REST only; needed to submit and cancel).
        domain: DDS domain id (default ``$PERCH_DDS_DOMAIN`` or 0).
        dds_config: Cyclone DDS configuration XML file (default ``$PERCH_DDS_CONFIG`` or
            the loopback-only ``deploy/cyclonedds/loopback.xml``).
        timeout: seconds to wait for the coordinator (connecting, and each reply).

    Raises:
        perch.PerchError: no coordinator answered on the domain within ``timeout``.
    """

    def __new__(cls, url=None, *args, **kwargs):
        if url is not None:
            from .rest_client import RestClient

            return RestClient(url, **{k: v for k, v in kwargs.items()
                                      if k in ("token", "token_file", "timeout")})
        return super().__new__(cls)

    def __init__(self, url=None, domain=None, dds_config=None, timeout=15, token=None,
                 token_file=None):
        self.domain = domain
        self._client = _perch.ServiceClient(
            "" if dds_config is None else os.fspath(dds_config),
            -1 if domain is None else int(domain), int(timeout))

    def submit(self, sweep, set=None, cells_per_job=0, samples_per_job=0):
        """Submits a sweep (path, YAML text or dict; checked here as ``perch run`` checks
        it) and returns its id. ``cells_per_job``/``samples_per_job``: 0 = the
        coordinator's default."""
        loaded = sweep if isinstance(sweep, _perch.Sweep) else load_sweep(sweep, set)
        return self._client.submit(loaded, int(cells_per_job), int(samples_per_job))

    def status(self, sweep_id=None):
        """Status of one sweep (a dict: state ``running``/``complete``/``cancelled``/
        ``failed``, trajectories done and total, jobs, counts per outcome, elapsed s,
        trajectories/s, submitter) or, without an id, a DataFrame of all sweeps."""
        rows = self._client.status(sweep_id or "")
        if sweep_id:
            return rows[0]
        import pandas as pd

        return pd.DataFrame(rows)

    def envelope(self, sweep_id):
        """The sweep's :class:`Envelope` as stored so far (partial while it runs; a complete
        one equals ``perch run``'s value for value)."""
        return Envelope(self._client.envelope(sweep_id))

    def cancel(self, sweep_id):
        """Cancels a sweep (results so far are kept); returns its status."""
        return self._client.cancel(sweep_id)

    def workers(self):
        """The connected workers as a DataFrame (threads, queue, jobs in flight, rate)."""
        import pandas as pd

        return pd.DataFrame(self._client.workers())

    def watch(self, sweep_id, interval=0.5):
        """A generator of the sweep's status (dicts, as :meth:`status`) every ``interval``
        seconds while it runs; the last one is its final state."""
        while True:
            s = self.status(sweep_id)
            yield s
            if s["state"] != "running":
                return
            time.sleep(interval)

    def wait(self, sweep_id, interval=0.5):
        """Waits until the sweep ends and returns its envelope.

        Raises:
            perch.PerchError: the sweep was cancelled or failed.
        """
        for s in self.watch(sweep_id, interval):
            last = s
        if last["state"] != "complete":
            from .errors import PerchError

            raise PerchError(f"sweep {sweep_id} ended {last['state']} {last['error']}".strip())
        return self.envelope(sweep_id)

    def __repr__(self):
        return f"<perch.Client: DDS domain {'default' if self.domain is None else self.domain}>"

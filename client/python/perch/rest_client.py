"""The coordinator's REST API from Python: :class:`RestClient` (``perch.Client(url)``).

Standard library only (``urllib``, no third-party HTTP package): the API is plain JSON over
HTTP(S) and server-sent events (service/api/API.md).
"""

import json
import os
import tempfile
import time
import urllib.error
import urllib.parse
import urllib.request

from . import _perch

from .client import Client
from .envelopes import _sweep_source, load_sweep, read_envelope
from .errors import InputError, PerchError


class RestClient:
    """A client of ``perch-coordinator --api-port N`` (or ``perch serve``) over its REST API.

    The same methods as the DDS :class:`perch.Client` (submit, status, envelope, cancel,
    workers, watch, wait), plus :meth:`events`, the sweep's live change feed. Reads need no
    token; submit and cancel need the coordinator's bearer token (printed once at its first
    start, stored beside its database as ``DB.api-token``).

    Args:
        url: the API's base, e.g. ``"http://127.0.0.1:8080"``.
        token: the bearer token, or None.
        token_file: a file holding it (e.g. the coordinator's ``DB.api-token``).
        timeout: seconds per request.
    """

    def __init__(self, url, token=None, token_file=None, timeout=15):
        self.url = url.rstrip("/")
        if token is None and token_file is not None:
            with open(token_file) as f:
                token = f.read().strip()
        self._token = token
        self.timeout = timeout

    # --- HTTP --------------------------------------------------------------------------
    def _request(self, method, path, body=None, content_type=None, auth=False):
        headers = {}
        if content_type:
            headers["Content-Type"] = content_type
        if auth:
            if not self._token:
                raise InputError(f"perch.Client({self.url!r}): {method} {path} changes state and "
                                 "needs the coordinator's token: give token= or token_file= "
                                 "(the DB.api-token file beside its database)")
            headers["Authorization"] = "Bearer " + self._token
        data = body.encode() if isinstance(body, str) else body
        req = urllib.request.Request(self.url + path, data=data, method=method, headers=headers)
        try:
            with urllib.request.urlopen(req, timeout=self.timeout) as r:
                return r.read()
        except urllib.error.HTTPError as e:
            try:
                message = json.loads(e.read().decode()).get("error", e.reason)
            except ValueError:
                message = str(e.reason)
            cls = InputError if 400 <= e.code < 500 else PerchError
            raise cls(f"{message} (HTTP {e.code} from {method} {self.url}{path})") from None
        except urllib.error.URLError as e:
            raise PerchError(f"no API answered at {self.url}: {e.reason}") from None

    def _json(self, method, path, **kw):
        return json.loads(self._request(method, path, **kw).decode())

    # --- the same methods as the DDS client ---------------------------------------------
    def submit(self, sweep, set=None):
        """Submits a sweep (path, YAML text or dict) and returns its id.

        The sweep is read here by the command line's own loader (as ``perch submit`` reads
        it): ``extends``, ``model_file``, ``effects``, ``set`` and ``set=`` (``--set``) are
        resolved where the files are, and the self-contained spec (every configuration's
        model inlined) is sent as JSON; the coordinator stores it exactly as a ``perch
        submit`` over DDS. Bad input raises here with the loader's file:line message,
        before anything is sent.
        """
        if isinstance(sweep, _perch.Sweep):
            loaded, name = sweep, "sweep.json"
        else:
            loaded = load_sweep(sweep, set)
            _, is_text, source = _sweep_source(sweep)
            name = "sweep.json" if is_text else os.path.basename(source)
        name = urllib.parse.quote(name)
        reply = self._json("POST", f"/api/v1/sweeps?filename={name}", body=loaded.json(),
                           content_type="application/json", auth=True)
        return reply["sweep_id"]

    def status(self, sweep_id=None):
        """One sweep's status (a dict with the DDS client's keys: state, trajectories_done,
        trajectories_total, jobs, by_outcome, trajectories_per_second, eta_s, elapsed_s,
        error, times) or, without an id, a DataFrame of all sweeps."""
        if sweep_id:
            return self._json("GET", f"/api/v1/sweeps/{urllib.parse.quote(sweep_id)}")
        import pandas as pd

        return pd.DataFrame(self._json("GET", "/api/v1/sweeps")["sweeps"])

    def envelope(self, sweep_id):
        """The sweep's :class:`perch.Envelope` as stored so far: the same files ``perch
        envelope ID --out`` writes, downloaded and read as ``perch.read_envelope`` reads
        them."""
        sid = urllib.parse.quote(sweep_id)
        with tempfile.TemporaryDirectory(prefix="perch-envelope-") as d:
            for name in ("envelope.json", "envelope.csv", "envelope.csv-metadata.json"):
                with open(os.path.join(d, name), "wb") as f:
                    f.write(self._request("GET", f"/api/v1/sweeps/{sid}/{name}"))
            return read_envelope(d)

    def cancel(self, sweep_id):
        """Cancels a sweep (results so far are kept); returns the API's reply."""
        return self._json("POST", f"/api/v1/sweeps/{urllib.parse.quote(sweep_id)}/cancel",
                          body=b"", auth=True)

    def workers(self):
        """Alive workers as a DataFrame (threads, queue, jobs in flight, recent traj/s,
        seconds since heard, healthy)."""
        import pandas as pd

        return pd.DataFrame(self._json("GET", "/api/v1/workers")["workers"])

    # The DDS client's: they only call status() and envelope().
    watch = Client.watch
    wait = Client.wait

    # --- live updates --------------------------------------------------------------------
    def events(self, sweep_id, last_event_id=None):
        """The sweep's server-sent events as ``(event, id, data)`` tuples: ``cells`` (data
        ``{"cells": [...]}``: every cell changed since the previous event, with its totals),
        ``progress`` and, last, ``end``. Reconnects by itself after a dropped connection
        with the last id seen, so no change is missed; ends after ``end``.

        Args:
            last_event_id: start after this id (an id an earlier call yielded).
        """
        sid = urllib.parse.quote(sweep_id)
        last = last_event_id
        while True:
            headers = {"Accept": "text/event-stream"}
            if last is not None:
                headers["Last-Event-ID"] = str(last)
            req = urllib.request.Request(f"{self.url}/api/v1/sweeps/{sid}/events",
                                         headers=headers)
            try:
                with urllib.request.urlopen(req, timeout=max(self.timeout, 30)) as r:
                    event, ident, data = "message", None, []
                    for raw in r:
                        line = raw.decode().rstrip("\r\n")
                        if line == "":
                            if data:
                                if ident is not None:
                                    last = ident
                                payload = json.loads("\n".join(data))
                                yield event, ident, payload
                                if event == "end":
                                    return
                            event, ident, data = "message", None, []
                        elif line.startswith(":"):
                            continue  # keep-alive comment
                        else:
                            field, _, value = line.partition(":")
                            value = value[1:] if value.startswith(" ") else value
                            if field == "event":
                                event = value
                            elif field == "id":
                                ident = value
                            elif field == "data":
                                data.append(value)
            except urllib.error.HTTPError as e:
                try:
                    message = json.loads(e.read().decode()).get("error", e.reason)
                except ValueError:
                    message = str(e.reason)
                raise (InputError if e.code < 500 else PerchError)(
                    f"{message} (HTTP {e.code} from GET {self.url}/api/v1/sweeps/{sid}/events)"
                ) from None
            except (urllib.error.URLError, ConnectionError, TimeoutError):
                time.sleep(0.5)  # dropped: reconnect with the last id seen

    def __repr__(self):
        return f"<perch.Client: REST API at {self.url}>"

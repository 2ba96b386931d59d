"""A small HTTP client for the coordinator's REST API and its server-sent events (Python 3
standard library only), for the real-process tests in tests/service and tests/web."""

import http.client
import json
import time


class Response:
    def __init__(self, status, headers, body):
        self.status = status
        self.headers = headers
        self.body = body

    def json(self):
        return json.loads(self.body)

    def text(self):
        return self.body.decode()


def request(port, method, path, body=None, headers=None, timeout=30):
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        if isinstance(body, str):
            body = body.encode()
        conn.request(method, path, body=body, headers=headers or {})
        r = conn.getresponse()
        return Response(r.status, {k.lower(): v for k, v in r.getheaders()}, r.read())
    finally:
        conn.close()


def wait_api(port, timeout=20):
    end = time.time() + timeout
    while time.time() < end:
        try:
            if request(port, "GET", "/api/v1", timeout=2).status == 200:
                return
        except OSError:
            pass
        time.sleep(0.1)
    raise RuntimeError(f"REST API on port {port} never came up")


class EventStream:
    """Reads a text/event-stream response event by event: next() returns
    (id, event, data, arrival_time) or None at the end of the stream."""

    def __init__(self, port, path, last_event_id=None, timeout=60):
        self.conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
        headers = {"Accept": "text/event-stream"}
        if last_event_id is not None:
            headers["Last-Event-ID"] = str(last_event_id)
        self.conn.request("GET", path, headers=headers)
        self.resp = self.conn.getresponse()
        self.status = self.resp.status
        self.last_id = last_event_id

    def next(self):
        event, data, eid = "message", [], None
        while True:
            line = self.resp.readline()
            if not line:
                return None
            line = line.decode().rstrip("\r\n")
            if line == "":
                if data or eid is not None:
                    if eid is not None:
                        self.last_id = eid
                    return eid, event, "\n".join(data), time.time()
                continue
            if line.startswith(":"):
                continue
            field, _, value = line.partition(":")
            value = value[1:] if value.startswith(" ") else value
            if field == "event":
                event = value
            elif field == "data":
                data.append(value)
            elif field == "id":
                eid = value

    def close(self):
        self.conn.close()

#!/usr/bin/env python3
"""The deployment front (scripts/front.sh: Debian's nginx, TLS with the certificate it makes) in front
of a real `cdpr-tune serve --token-file`, and issue 29's slow-client attack with and without it:

- through the front: TLS verified against the made certificate, the token still required, the
  service's --max-body mirrored (413 in the service's error format), Server-Sent Events arriving as
  they are written (not buffered to the end);
- 1 100 sockets sending a byte every 3 s (raw TCP and TLS, reconnecting when closed), against the
  front and then against the service itself (its --max-connections and --request-timeout): /healthz
  is answered within 100 ms throughout, and the service stays up.

Every loop is bounded in count and time; only 127.0.0.1 is contacted.
usage: front_test.py CDPR_TUNE_BINARY scripts/front.sh
"""
import http.client
import json
import os
import resource
import shutil
import socket
import ssl
import subprocess
import sys
import tempfile
import threading
import time

BINARY, FRONT = sys.argv[1], sys.argv[2]
TOKEN = "s3cret"
SOCKETS = 1100
failures, passed = [], [0]


def check(ok, message):
    print(("ok   " if ok else "FAIL ") + message, flush=True)
    if ok:
        passed[0] += 1
    else:
        failures.append(message)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_service(work):
    with open(os.path.join(work, "token"), "w") as f:
        f.write(TOKEN + "\n")
    service = subprocess.Popen([BINARY, "serve", "--listen", "127.0.0.1:0", "--data-dir", os.path.join(work, "var"),
                                "--token-file", os.path.join(work, "token")], stdout=subprocess.PIPE, text=True)
    line = service.stdout.readline()  # "cdpr-tune serving on http://127.0.0.1:PORT (data in …)"
    return service, int(line.split("http://127.0.0.1:")[1].split()[0])


def start_front(work, upstream):
    """nginx on a free port, up to 5 tries: a port found free can be taken before nginx binds it
    (Open MPI's daemons in the tests before this one bind ports at random), and then nginx exits."""
    for _ in range(5):
        port = free_port()
        env = dict(os.environ, CDPR_FRONT_LISTEN=f"127.0.0.1:{port}", CDPR_UPSTREAM=f"127.0.0.1:{upstream}",
                   CDPR_FRONT_DIR=os.path.join(work, "front"))
        front = subprocess.Popen(["bash", FRONT], env=env, stdout=subprocess.DEVNULL)
        for _ in range(100):  # up to 10 s for the certificate and the start
            if front.poll() is not None:
                break  # nginx did not start (the port was taken): another port
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
            except OSError:
                time.sleep(0.1)
                continue
            time.sleep(0.2)  # whoever answered must be our nginx, still running
            if front.poll() is None:
                return front, port
            break
        if front.poll() is None:
            front.kill()
        front.wait()
    raise RuntimeError("the front did not start")


class Client:
    def __init__(self, port, context=None):
        self.port, self.context = port, context

    def request(self, method, path, body=None, token=True, timeout=30):
        if self.context:
            c = http.client.HTTPSConnection("127.0.0.1", self.port, context=self.context, timeout=timeout)
        else:
            c = http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout)
        headers = {"Authorization": "Bearer " + TOKEN} if token else {}
        if body is not None:
            headers["Content-Type"] = "application/json"
        c.request(method, path, body=body, headers=headers)
        r = c.getresponse()
        data = r.read()
        c.close()
        return r.status, r.getheader("Content-Type", ""), data

    def healthz_seconds(self):
        t0 = time.monotonic()
        status, _, _ = self.request("GET", "/healthz", token=False, timeout=20)
        return time.monotonic() - t0 if status == 200 else float("inf")


def through_the_front(client):
    check(client.request("GET", "/healthz", token=False)[0] == 200, "front: /healthz over TLS, certificate verified")
    check(client.request("GET", "/v1/jobs", token=False)[0] == 401, "front: the token is still required (401)")
    check(client.request("GET", "/v1/jobs")[0] == 200, "front: with the token, 200")
    status, kind, body = client.request("POST", "/v1/jobs", body=b"{" + b" " * (2 << 20) + b"}")
    check(status == 413 and kind.startswith("application/json") and "max-body" in json.loads(body)["error"]["message"],
          f"front: a 2 MiB body is a 413 in the service's error format ({status})")
    # A job of ≈ 2 s; its events must arrive while it runs, not all at its end.
    status, _, body = client.request("POST", "/v1/jobs", body=json.dumps({"simulation": {"duration": 3.0}}))
    job = json.loads(body)["id"]
    c = http.client.HTTPSConnection("127.0.0.1", client.port, context=client.context, timeout=30)
    c.request("GET", f"/v1/jobs/{job}/events", headers={"Authorization": "Bearer " + TOKEN})
    r = c.getresponse()
    opened, first, progress, last = time.monotonic(), None, 0, None
    while last is None and time.monotonic() - opened < 60:
        line = r.fp.readline().decode()
        if not line:
            break
        if line.startswith("event: progress"):
            progress += 1
            first = first or time.monotonic()
        elif line.startswith("event: status"):
            last = time.monotonic()
    c.close()
    check(progress == 250 and first is not None and last is not None and last - first > 0.5,
          f"front: {progress} progress events streamed, the first {0 if first is None or last is None else last - first:.2f} s "
          "before the final status")


def attack(port, context, seconds, label, client):
    """SOCKETS connections sending a byte every 3 s (reconnecting when closed) while /healthz is probed."""
    stop = threading.Event()
    opened = [0]

    def connect(i):
        s = socket.create_connection(("127.0.0.1", port), timeout=5)
        if context and i % 2:  # half complete TLS and then trickle a request; half never start the handshake
            s = context.wrap_socket(s, server_hostname="127.0.0.1")
        s.setblocking(False)
        opened[0] += 1
        return s

    def trickle():
        socks = []
        for i in range(SOCKETS):
            if stop.is_set():
                break
            try:
                socks.append(connect(i))
            except OSError:
                socks.append(None)
        rounds = 0
        while not stop.wait(3.0) and rounds < 40:
            rounds += 1
            for i, s in enumerate(socks):
                try:
                    if s is None:
                        raise OSError
                    if context and i % 2 == 0:  # a TLS port that never sees a ClientHello: only held open
                        try:
                            if s.recv(1, socket.MSG_PEEK) == b"":
                                raise OSError  # closed by the front: open another
                        except BlockingIOError:
                            pass  # still open, nothing to read
                        continue
                    s.send(b"GET /healthz HTTP/1.1\r\nX-Slow: "[rounds % 30:rounds % 30 + 1] or b"x")
                except (OSError, ssl.SSLError):
                    try:
                        if s:
                            s.close()
                        socks[i] = connect(i)
                    except OSError:
                        socks[i] = None
        for s in socks:
            if s:
                s.close()

    t = threading.Thread(target=trickle)
    t.start()
    time.sleep(2.0)  # most sockets open
    worst, probes = 0.0, 0
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        worst = max(worst, client.healthz_seconds())
        probes += 1
        time.sleep(0.25)
    stop.set()
    t.join()
    check(worst < 0.1, f"{label}: {SOCKETS} slow sockets ({opened[0]} connections made): /healthz in at most "
                       f"{worst * 1000:.1f} ms over {probes} probes")


def main():
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))
    work = tempfile.mkdtemp(prefix="cdpr-front-")
    service = front = None
    try:
        service, service_port = start_service(work)
        front, front_port = start_front(work, service_port)
        context = ssl.create_default_context(cafile=os.path.join(work, "front", "cert.pem"))
        tls = Client(front_port, context)
        through_the_front(tls)
        attack(front_port, context, 12, "through nginx", tls)
        attack(service_port, None, 12, "the service alone", Client(service_port))
        check(service.poll() is None, "the service is still running")
    finally:
        for p in (front, service):
            if p and p.poll() is None:
                p.terminate()
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
        shutil.rmtree(work, ignore_errors=True)
    print(f"{passed[0]} passed, {len(failures)} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

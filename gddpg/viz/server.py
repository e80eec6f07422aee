"""The meshcat server process: start it, talk to it without blocking, stop it.

meshcat's server (tornado + zmq) runs in a child process. It serves the
viewer page over HTTP and forwards commands it receives on a zmq REP socket
to every connected browser. We talk to it with a zmq DEALER socket so that
sending never waits for a reply: replies are drained opportunistically and,
when too many are outstanding (a slow browser), frames are dropped instead
of stalling the caller.

Run as ``python -m gddpg.viz.server [--port P] [--host H] [--parent PID]``:
prints ``zmq_url=...`` and ``web_url=...`` and serves until the parent
process is gone.
"""

from __future__ import annotations

import argparse
import os
import select
import struct
import subprocess
import sys
import tempfile
import time
import weakref
from pathlib import Path

DEFAULT_WEB_PORT = 7000  # meshcat's default; the next free port upward is used
BATCH = b"gddpg_batch"  # our server's extra command: (type, path, data) triples in one zmq message
_HEADER = struct.Struct("<HHI")  # lengths of type, path, data of each command in a batch


class ServerError(RuntimeError):
    """The meshcat server could not be started (port busy, meshcat missing, timeout)."""


class ServerProcess:
    """A running meshcat server and a non-blocking command channel to it.

    Args:
        port: HTTP port of the viewer page, in [1, 65535]; None picks the
            first free port from 7000 upward. A busy explicit port raises
            :class:`ServerError`.
        host: interface to listen on ("127.0.0.1": this machine only).
        start_timeout: seconds to wait for the server to come up, > 0.
        max_pending: batches sent but not yet acknowledged at which new
            frames are dropped, >= 1.
    """

    def __init__(
        self, port: int | None = None, host: str = "127.0.0.1", start_timeout: float = 30.0, max_pending: int = 100
    ):
        if port is not None and (not isinstance(port, int) or isinstance(port, bool) or not 1 <= port <= 65535):
            raise ValueError(f"port must be None or an integer in [1, 65535]; got {port!r}")
        if not isinstance(start_timeout, (int, float)) or start_timeout <= 0:
            raise ValueError(f"start_timeout must be a number > 0 (seconds); got {start_timeout!r}")
        if not isinstance(max_pending, int) or max_pending < 1:
            raise ValueError(f"max_pending must be an integer >= 1; got {max_pending!r}")
        try:
            import zmq
        except ImportError as exc:
            raise ImportError("the live viewer needs meshcat and pyzmq (pip install 'gddpg[viz]')") from exc
        self._zmq = zmq
        self.max_pending = max_pending
        self.pending = 0
        self.sent = 0
        self.dropped = 0
        self.log_path = Path(tempfile.mkstemp(prefix="gddpg-meshcat-", suffix=".log")[1])
        args = [sys.executable, "-u", "-m", "gddpg.viz.server", "--host", host, "--parent", str(os.getpid())]
        if port is not None:
            args += ["--port", str(port)]
        with open(self.log_path, "wb") as log:
            # Own session: Ctrl-C in a notebook must not kill the server; we stop it ourselves.
            self.proc = subprocess.Popen(
                args, stdout=subprocess.PIPE, stderr=log, stdin=subprocess.DEVNULL, start_new_session=True
            )
        # Stops the server when this object is collected or at interpreter exit, whichever is first
        # (a notebook cell re-run drops the old viewer); the server also exits if we are killed.
        self._finalizer = weakref.finalize(self, _stop, self.proc, self.log_path)
        try:
            lines = self._read_urls(start_timeout)
        except BaseException:
            self.close()
            raise
        self.zmq_url, self.web_url = lines["zmq_url"], lines["web_url"]
        self.port = int(self.web_url.rsplit(":", 1)[1].split("/")[0])
        self._sock = zmq.Context.instance().socket(zmq.DEALER)
        self._sock.setsockopt(zmq.LINGER, 0)
        self._sock.connect(self.zmq_url)

    def _read_urls(self, timeout: float) -> dict[str, str]:
        found: dict[str, str] = {}
        deadline = time.monotonic() + timeout
        out = self.proc.stdout
        while len(found) < 2:
            left = deadline - time.monotonic()
            if left <= 0:
                raise ServerError(f"the meshcat server did not start within {timeout:g} s (log: {self.log_path})")
            ready, _, _ = select.select([out], [], [], min(left, 0.5))
            if ready:
                line = out.readline().decode("utf-8", "replace").strip()
                key, _, value = line.partition("=")
                if key == "error":
                    raise ServerError(value)
                if key in ("zmq_url", "web_url"):
                    found[key] = value
            if self.proc.poll() is not None and not ready:
                raise ServerError(
                    f"the meshcat server exited with code {self.proc.returncode}: {self.log_path.read_text()[-2000:]}"
                )
        return found

    @property
    def alive(self) -> bool:
        """Whether the server process is running."""
        return self.proc is not None and self.proc.poll() is None

    def drain(self) -> None:
        """Collect the server's acknowledgements that have arrived (never waits)."""
        zmq = self._zmq
        while self.pending > 0:
            try:
                self._sock.recv_multipart(zmq.NOBLOCK)
            except zmq.Again:
                return
            self.pending -= 1

    def send(self, messages: list[tuple[str, str, bytes]], force: bool = False) -> bool:
        """Queue commands ``(type, path, msgpack bytes)`` as one batch; False if dropped (server busy).

        Args:
            messages: the commands, applied in order.
            force: send even when over ``max_pending`` (scene setup must not be lost).
        """
        if not messages:
            return True
        self.drain()
        if not force and self.pending >= self.max_pending:
            self.dropped += 1
            return False
        # DEALER -> REP: an empty delimiter frame first, as REQ would add; then one
        # zmq message for the whole batch (our server unpacks it), not one per command.
        parts = []
        for kind, path, data in messages:
            k, p = kind.encode(), path.encode()
            parts += (_HEADER.pack(len(k), len(p), len(data)), k, p, data)
        self._sock.send_multipart([b"", BATCH, b"".join(parts)])
        self.pending += 1
        self.sent += len(messages)
        return True

    def flush(self, timeout: float = 5.0) -> bool:
        """Wait up to ``timeout`` s until the server acknowledged everything sent (tests, export)."""
        deadline = time.monotonic() + timeout
        while self.pending > 0 and time.monotonic() < deadline:
            if self._sock.poll(50):
                self.drain()
        return self.pending == 0

    def request(self, kind: bytes, timeout: float = 10.0) -> bytes:
        """A one-frame request with a reply, after everything queued is acknowledged.

        Args:
            kind: meshcat's request name, ``b"url"`` or ``b"get_scene"``.
            timeout: seconds to wait for each of the flush and the reply.
        """
        if not self.flush(timeout):
            raise ServerError("the meshcat server did not acknowledge queued commands")
        self._sock.send_multipart([b"", kind])
        if not self._sock.poll(int(timeout * 1000)):
            raise ServerError(f"the meshcat server did not answer {kind!r} within {timeout:g} s")
        return self._sock.recv_multipart()[-1]

    def close(self) -> None:
        """Stop the server process and close the socket (idempotent)."""
        sock = getattr(self, "_sock", None)
        if sock is not None:
            sock.close(0)
            self._sock = None
        finalizer = getattr(self, "_finalizer", None)
        if finalizer is not None:
            finalizer()


def _stop(proc: subprocess.Popen, log_path: Path) -> None:
    crashed = proc.poll() not in (None, 0)
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(3)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    if proc.stdout is not None:
        proc.stdout.close()
    if not crashed:  # keep the log only when it explains a failure
        log_path.unlink(missing_ok=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="meshcat server for gddpg (stops when its parent process exits)")
    parser.add_argument("--port", type=int, default=None, help="HTTP port; default: first free from 7000")
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--parent", type=int, default=None, help="exit when this process id is gone")
    args = parser.parse_args(argv)
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class _Swallow:
        def send(self, *args, **kwargs) -> None:  # the per-command "ok" inside a batch
            pass

    class BatchBridge(ZMQWebSocketBridge):
        """meshcat's bridge, plus one command that carries many (one reply for all)."""

        def handle_zmq(self, frames):
            if frames[0] != BATCH:
                return super().handle_zmq(frames)
            socket, self.zmq_socket = self.zmq_socket, _Swallow()
            payload, at = frames[1], 0
            try:
                while at < len(payload):
                    nk, np_, nd = _HEADER.unpack_from(payload, at)
                    at += _HEADER.size
                    kind, path, data = (
                        payload[at : at + nk],
                        payload[at + nk : at + nk + np_],
                        payload[at + nk + np_ : at + nk + np_ + nd],
                    )
                    at += nk + np_ + nd
                    super().handle_zmq([kind, path, data])
            finally:
                self.zmq_socket = socket
            socket.send(b"ok")

    try:
        bridge = BatchBridge(host=args.host, port=args.port)
    except OSError as exc:
        print(
            f"error=port {args.port} on {args.host} is not available ({exc}); pass port=None for the next free port",
            flush=True,
        )
        return 3
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    os.dup2(2, 1)  # later prints go to the log: nobody reads our stdout pipe any more
    if args.parent is not None:
        import tornado.ioloop

        def check_parent() -> None:
            try:
                os.kill(args.parent, 0)
            except OSError:
                bridge.ioloop.stop()

        tornado.ioloop.PeriodicCallback(check_parent, 1000).start()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""One connection to the coordinator: Hello, Welcome, then tasks in and results out until the
stream ends or the worker, told to stop, has finished or handed back every task it holds.

Hello carries the worker's name, slots, the protocol version and the evaluator's fingerprint;
after Welcome the worker asks for a task per slot, and each result (batched by the Outbox)
asks for the next. Heartbeats go out from a thread of their own at the interval Welcome gives,
so a long evaluation never costs the worker its leases. The coordinator's messages are read
on a thread of their own too and handed to the session's loop, which runs on the caller's
thread (the main thread, where signals land). Cancelled tasks not yet started are skipped.
Told to stop, the worker asks for nothing more, hands back at once any task that still
arrives, finishes what it holds within its grace, hands back what is still unfinished then
(HandBack: no fault, no attempt counted), closes its stream and waits briefly for the
coordinator to close its side.
"""

import logging
import queue
import threading
import time
from dataclasses import dataclass

import grpc

from . import wire
from .bundles import FetchError
from .channel import dial
from .outbox import Outbox

log = logging.getLogger("trot_evaluator")

# Heartbeat interval when Welcome gives none (s), as the Rust worker's.
DEFAULT_HEARTBEAT = 2.0
# How long a stopping worker waits for the coordinator to close the stream after its last message.
CLOSE_WAIT = 1.0
# How often the session's loop looks at the clock and the stop flag while nothing arrives (s).
TICK = 0.1
# gRPC codes that retrying cannot mend: a refusal of this worker.
REFUSALS = (
    grpc.StatusCode.FAILED_PRECONDITION,
    grpc.StatusCode.INVALID_ARGUMENT,
    grpc.StatusCode.UNAUTHENTICATED,
)


class Refused(Exception):
    """The coordinator turned the worker away: a wrong or missing token, another protocol
    version, a malformed Hello."""


class Lost(Exception):
    """The connection failed or ended abnormally: dial again."""


@dataclass(frozen=True)
class Identity:
    """Who the worker says it is in Hello."""

    name: str
    slots: int
    version: str
    fingerprint: str
    # What it evaluates with, as `key=value` strings (runs state what they require).
    capabilities: list


def _lost_or_refused(error):
    """The exception for a gRPC error: a refusal, or a lost connection."""
    if error.code() in REFUSALS:
        return Refused(f"the coordinator refused this worker: {error.details()}")
    return Lost(f"the stream broke: {error.code().name}: {error.details()}")


class Session:
    """One connection's tasks, results and cancellations (task ids are a coordinator's own, so
    a new connection starts afresh)."""

    def __init__(self, coordinator, credentials, identity, pool, grace):
        self._coordinator = coordinator
        self._credentials = credentials
        self._identity = identity
        self._pool = pool
        self._grace = grace
        self._outbox = Outbox()
        self._events = queue.Queue()
        self._lock = threading.Lock()
        self._held = set()
        self._cancelled = set()
        self._stub = None
        # Whether the coordinator welcomed this worker on this connection.
        self.welcomed = False

    # Called from the slot threads.

    def take_cancelled(self, task_id):
        with self._lock:
            if task_id in self._cancelled:
                self._cancelled.discard(task_id)
                return True
            return False

    def finished(self, result):
        """A task's result: sent if the task is still held (not handed back, same connection)."""
        with self._lock:
            # A cancellation that came after the task started is forgotten with it.
            self._cancelled.discard(result.task_id)
            if result.task_id not in self._held:
                return
            self._held.discard(result.task_id)
            self._outbox.result(result)
        self._events.put(("result", None))

    def fetch_bundle(self, bundle_hash):
        """The bundle's (path, bytes) files, over this connection."""
        request = wire.pb.FetchBundleRequest(hash=bundle_hash)
        try:
            bundle = self._stub.FetchBundle(request, metadata=self._credentials.metadata())
        except grpc.RpcError as e:
            raise FetchError(f"fetching bundle {bundle_hash}: {e.details()}") from e
        return [(f.path, f.content) for f in bundle.files]

    # The connection, on the caller's thread.

    def run(self, stopping):
        """Serves until the stream ends ("closed") or the worker has stopped ("stopped", once
        `stopping` is set); raises Lost or Refused."""
        channel = dial(self._coordinator, self._credentials)
        ended = threading.Event()
        try:
            self._stub = wire.rpc.WorkerServiceStub(channel)
            interval = self._attach()
            threading.Thread(
                target=self._beat, args=(interval, ended), name="trot-heartbeat", daemon=True
            ).start()
            self._outbox.send(
                wire.message(work_request=wire.pb.WorkRequest(slots=self._identity.slots))
            )
            return self._serve(stopping)
        finally:
            ended.set()
            self._outbox.close()
            channel.close()

    def _attach(self):
        """Says Hello, starts reading the coordinator's messages, and returns the heartbeat
        interval (s) once welcomed."""
        i = self._identity
        hello = wire.pb.Hello(
            name=i.name,
            slots=i.slots,
            protocol_version=wire.PROTOCOL_VERSION,
            version=i.version,
            fingerprint=i.fingerprint,
            capabilities=i.capabilities,
        )
        self._outbox.send(wire.message(hello=hello))
        responses = self._stub.Attach(iter(self._outbox), metadata=self._credentials.metadata())
        try:
            first = next(responses)
        except grpc.RpcError as e:
            raise _lost_or_refused(e) from e
        except StopIteration as e:
            raise Lost("no welcome from the coordinator") from e
        if first.WhichOneof("kind") != "welcome":
            raise Lost("no welcome from the coordinator")
        log.info("joined as %s", first.welcome.worker_id)
        self.welcomed = True
        threading.Thread(
            target=self._read, args=(responses,), name="trot-inbox", daemon=True
        ).start()
        ms = first.welcome.heartbeat_interval_ms
        return ms / 1000 if ms else DEFAULT_HEARTBEAT

    def _read(self, responses):
        try:
            for message in responses:
                self._events.put(("message", message))
            self._events.put(("closed", None))
        except grpc.RpcError as e:
            self._events.put(("error", e))

    def _beat(self, interval, ended):
        while not ended.wait(interval):
            self._outbox.send(wire.message(heartbeat=wire.pb.Heartbeat()))

    def _hand_back(self, task_ids):
        if task_ids:
            self._outbox.send(wire.message(hand_back=wire.pb.HandBack(task_ids=task_ids)))

    def _serve(self, stopping):
        hand_back_at = None
        while True:
            if stopping.is_set() and hand_back_at is None:
                with self._lock:
                    self._outbox.stop_asking()
                    log.info(
                        "stopping: finishing the %d tasks held within %s s",
                        len(self._held),
                        self._grace,
                    )
                hand_back_at = time.monotonic() + self._grace
            if hand_back_at is not None:
                with self._lock:
                    if time.monotonic() >= hand_back_at and self._held:
                        log.info("grace over: handing back %d unfinished tasks", len(self._held))
                        self._hand_back(sorted(self._held))
                        self._held.clear()
                    if not self._held:
                        return self._close()
            try:
                kind, payload = self._events.get(timeout=TICK)
            except queue.Empty:
                continue
            if kind == "closed":
                return "closed"
            if kind == "error":
                raise _lost_or_refused(payload)
            if kind == "message":
                self._handle(payload, stopping_since=hand_back_at)

    def _handle(self, message, stopping_since):
        kind = message.WhichOneof("kind")
        if kind == "task":
            task = message.task
            if stopping_since is not None:
                self._hand_back([task.task_id])
                return
            with self._lock:
                self._held.add(task.task_id)
            self._pool.submit(task, self)
        elif kind == "cancel":
            with self._lock:
                self._cancelled.update(message.cancel.task_ids)
        elif kind == "goodbye":
            raise Lost("the coordinator is stopping")

    def _close(self):
        """Ends the stream and waits (briefly) for the coordinator to end its side."""
        self._outbox.close()
        deadline = time.monotonic() + CLOSE_WAIT
        while (left := deadline - time.monotonic()) > 0:
            try:
                kind, _ = self._events.get(timeout=left)
            except queue.Empty:
                break
            if kind in ("closed", "error"):
                break
        return "stopped"

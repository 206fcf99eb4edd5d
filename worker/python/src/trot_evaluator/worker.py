"""`serve`: an evaluator as a trot worker, connection after connection until it is told to stop.

When the coordinator goes away (unreachable, the stream broken, Goodbye because it is
stopping) the worker dials again after a back-off that doubles from 0.1 s up to 5 s and
starts again from 0.1 s after every connection that was welcomed; only a refusal that
retrying cannot mend (a wrong token, another protocol version) or an unusable URL ends it,
with an exception. SIGTERM and SIGINT (when serve runs on the main thread) and SIGUSR1 (which
Slurm sends before a job's time limit) stop it as the session module says.
"""

import logging
import os
import signal
import socket
import threading
from importlib.metadata import version

from .bundles import BundleCache
from .channel import Credentials
from .fingerprint import fingerprint
from .session import Identity, Lost, Session
from .slots import SlotPool

log = logging.getLogger("trot_evaluator")

FIRST_RETRY = 0.1
LAST_RETRY = 5.0
# Most slots the coordinator accepts in a Hello (trot_proto::limits::MAX_SLOTS).
MAX_SLOTS = 1024
STOP_SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGUSR1)


def default_cache():
    """~/.cache/trot-evaluator (or under XDG_CACHE_HOME)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "trot-evaluator")


# What an evaluator that declares nothing offers: runs must require it to reach it.
DEFAULT_CAPABILITIES = ("simulator=python",)


def capabilities_of(evaluate):
    """The capabilities an evaluate function declares (its `capabilities` attribute, a list of
    `key=value` strings), or DEFAULT_CAPABILITIES."""
    return list(getattr(evaluate, "capabilities", None) or DEFAULT_CAPABILITIES)


def identity_of(evaluate):
    """The identity an evaluate function declares (its `identity` attribute), or its module
    and name."""
    declared = getattr(evaluate, "identity", None)
    return declared or f"{evaluate.__module__}.{evaluate.__qualname__}"


def serve(
    evaluate,
    coordinator="http://127.0.0.1:50051",
    *,
    slots=1,
    name=None,
    identity=None,
    capabilities=None,
    processes=False,
    cache=None,
    token=None,
    tls_ca=None,
    tls_cert=None,
    tls_key=None,
    grace=10.0,
    stop=None,
):
    """Serves the coordinator at `coordinator` with `evaluate(robot, gait, settings) -> Outcome`
    until told to stop (a signal, or the threading.Event `stop` set); returns then.

    slots: candidates evaluated at once (threads, or with `processes` an evaluator process
    each). identity: who the evaluator is, which its fingerprint is derived from (default:
    evaluate's `identity` attribute, or its module and name). capabilities: what it evaluates
    with, `key=value` strings that runs require (`--requires`; default: evaluate's
    `capabilities` attribute, or simulator=python). cache: the bundle cache folder.
    token, tls_*: as `trot worker`'s. grace: seconds a stopping worker may finish its tasks
    before handing them back."""
    if not 1 <= slots <= MAX_SLOTS:
        raise ValueError(f"slots = {slots}: must be in 1..={MAX_SLOTS}")
    if grace < 0:
        raise ValueError(f"grace = {grace}: must be >= 0 seconds")
    identity = identity or identity_of(evaluate)
    me = Identity(
        name=name or f"{socket.gethostname()}-{os.getpid()}",
        slots=slots,
        version=f"trot-evaluator {version('trot-evaluator')}: {identity}",
        fingerprint=fingerprint(identity),
        capabilities=list(capabilities or capabilities_of(evaluate)),
    )
    credentials = Credentials(token, tls_ca, tls_cert, tls_key)
    stopping = stop or threading.Event()
    restore = _on_stop_signals(stopping)
    log.info(
        "evaluator '%s' (%s) with %d slots, fingerprint %s, offering %s, dialling %s",
        me.name,
        identity,
        slots,
        me.fingerprint,
        " ".join(me.capabilities),
        coordinator,
    )
    pool = SlotPool(slots, evaluate, BundleCache(cache or default_cache()), processes)
    try:
        _serve_until_stopped(coordinator, credentials, me, pool, grace, stopping)
    finally:
        pool.stop()
        restore()


def _serve_until_stopped(coordinator, credentials, me, pool, grace, stopping):
    retry = FIRST_RETRY
    while not stopping.is_set():
        session = Session(coordinator, credentials, me, pool, grace)
        try:
            ended = session.run(stopping)
            why = "the coordinator closed the stream"
        except Lost as lost:
            ended, why = "lost", str(lost)
        if ended == "stopped":
            return
        if session.welcomed:
            retry = FIRST_RETRY
        log.warning("%s; retrying in %.1f s", why, retry)
        stopping.wait(retry)
        retry = min(retry * 2, LAST_RETRY)


def _on_stop_signals(stopping):
    """Sets `stopping` on a stop signal, when on the main thread; returns what undoes that."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None

    def stop(signum, _frame):
        log.info("%s: stopping", signal.Signals(signum).name)
        stopping.set()

    previous = {s: signal.signal(s, stop) for s in STOP_SIGNALS}
    return lambda: [signal.signal(s, handler) for s, handler in previous.items()]

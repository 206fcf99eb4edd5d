"""An evaluator's fingerprint: the 16 lowercase hex digits its Hello carries, which runs are
pinned to (RunSpec.worker_fingerprint). trot's Rust worker derives its own from its build and
the bits of a reference episode; an evaluator here declares who it is instead (its name and
version, and the versions of what it simulates with), and the fingerprint is the first 16 hex
digits of the SHA-256 of that identity. Change the identity whenever the evaluator's answers
change, so that a run is never served by two evaluators that answer differently.
"""

import hashlib


def fingerprint(identity):
    """The fingerprint of the evaluator that calls itself `identity` (a non-empty string)."""
    if not isinstance(identity, str) or not identity.strip():
        raise ValueError(f"an evaluator's identity must be a non-empty string, not {identity!r}")
    return hashlib.sha256(identity.encode()).hexdigest()[:16]

"""Dialling the coordinator: its URL (http:// in plain text, https:// with TLS, verified with a
CA file or the system's roots, presenting a client certificate if given) and the bearer token
every call carries. Messages may be as large as trot's (a 64 MiB bundle and its framing).
"""

from dataclasses import dataclass

import grpc

# trot_proto::limits::MAX_MESSAGE_BYTES: the largest bundle (64 MiB) and 1 MiB more.
MAX_MESSAGE_BYTES = (64 << 20) + (1 << 20)


class DialError(Exception):
    """The URL or the TLS files are unusable: retrying cannot mend it."""


@dataclass(frozen=True)
class Credentials:
    """The bearer token (None: none) and, for https://, the TLS files (PEM paths)."""

    token: str | None = None
    tls_ca: str | None = None
    tls_cert: str | None = None
    tls_key: str | None = None

    def metadata(self):
        """The call metadata: the token, if any."""
        return () if self.token is None else (("authorization", f"Bearer {self.token}"),)


def _read(path, what):
    if path is None:
        return None
    try:
        with open(path, "rb") as f:
            return f.read()
    except OSError as e:
        raise DialError(f"reading the {what} {path}: {e.strerror}") from e


def dial(url, credentials):
    """A channel to the coordinator at `url`."""
    options = [
        ("grpc.max_receive_message_length", MAX_MESSAGE_BYTES),
        ("grpc.max_send_message_length", MAX_MESSAGE_BYTES),
    ]
    if url.startswith("http://"):
        return grpc.insecure_channel(url.removeprefix("http://"), options=options)
    if url.startswith("https://"):
        tls = grpc.ssl_channel_credentials(
            root_certificates=_read(credentials.tls_ca, "CA certificate"),
            private_key=_read(credentials.tls_key, "TLS key"),
            certificate_chain=_read(credentials.tls_cert, "TLS certificate"),
        )
        return grpc.secure_channel(url.removeprefix("https://"), tls, options=options)
    raise DialError(f"coordinator URL {url!r}: must start with http:// or https://")

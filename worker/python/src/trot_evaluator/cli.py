"""`trot-evaluator`: serve an evaluate function, named MODULE:FUNCTION, as a trot worker.

    trot-evaluator --coordinator http://127.0.0.1:50051 --slots 2 my_module:evaluate
    trot-evaluator --slots 2 --processes trot_evaluator.pybullet:evaluate

The options are `trot worker`'s where they mean the same (--coordinator, --slots, --name,
--cache, --grace, --token-file, --tls-ca, --tls-cert, --tls-key; the token also from
TROT_WORKER_TOKEN), plus --identity and --processes. Exit codes: 0 once stopped by a signal,
2 for a wrong command line (argparse's), 3 for an evaluator or option that cannot be used,
4 when the coordinator refuses the worker.
"""

import argparse
import importlib
import logging
import os
import sys

from .bundles import CacheFolderError
from .channel import DialError
from .session import Refused
from .worker import MAX_SLOTS, serve

TOKEN_ENV = "TROT_WORKER_TOKEN"
INVALID_INPUT = 3
REFUSED = 4


class InvalidInput(Exception):
    """An option or evaluator that cannot be used; the message names it."""


def load_function(reference):
    """The function `reference` (MODULE:FUNCTION) names."""
    module_name, _, function_name = reference.partition(":")
    if not module_name or not function_name:
        raise InvalidInput(f"{reference!r}: name the evaluate function as MODULE:FUNCTION")
    try:
        module = importlib.import_module(module_name)
    except ImportError as e:
        raise InvalidInput(f"{reference!r}: cannot import {module_name}: {e}") from e
    function = getattr(module, function_name, None)
    if not callable(function):
        raise InvalidInput(f"{reference!r}: {module_name} has no function {function_name}")
    return function


def read_token(path):
    """The token from the file `path`, else from TROT_WORKER_TOKEN; printable ASCII."""
    if path is not None:
        try:
            with open(path) as f:
                token = f.read()
        except OSError as e:
            raise InvalidInput(f"reading the token file {path}: {e.strerror}") from e
    else:
        token = os.environ.get(TOKEN_ENV, "")
    token = token.strip()
    if token and not all(33 <= ord(c) <= 126 for c in token):
        raise InvalidInput("the token must be printable ASCII without spaces")
    return token or None


def parser():
    p = argparse.ArgumentParser(
        prog="trot-evaluator", description="Serve an evaluate function as a trot worker."
    )
    p.add_argument("function", help="the evaluate function, as MODULE:FUNCTION")
    p.add_argument("--coordinator", default="http://127.0.0.1:50051", help="the coordinator's URL")
    p.add_argument(
        "--slots", type=int, default=1, help=f"candidates evaluated at once (1..{MAX_SLOTS})"
    )
    p.add_argument(
        "--processes",
        action="store_true",
        help="an evaluator process per slot (for evaluators that hold the GIL)",
    )
    p.add_argument("--name", help="the name shown in `trot workers` (default: host name and pid)")
    p.add_argument(
        "--identity",
        help="who the evaluator is, hashed into its fingerprint (default: the function's "
        "`identity` attribute, or its module and name)",
    )
    p.add_argument(
        "--capability",
        action="append",
        metavar="KEY=VALUE",
        help="what the evaluator evaluates with, which runs require (repeatable; default: the "
        "function's `capabilities` attribute, or simulator=python)",
    )
    p.add_argument("--cache", help="the bundle cache folder (default: ~/.cache/trot-evaluator)")
    p.add_argument(
        "--grace",
        type=float,
        default=10.0,
        help="seconds to finish the tasks held once told to stop",
    )
    p.add_argument("--token-file", help=f"file holding the worker token (default: ${TOKEN_ENV})")
    p.add_argument(
        "--tls-ca", help="for https://: the CA certificate (PEM) to verify the coordinator with"
    )
    p.add_argument("--tls-cert", help="a client certificate (PEM) to present")
    p.add_argument("--tls-key", help="the private key (PEM) of --tls-cert")
    return p


def main(argv=None):
    args = parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="trot-evaluator: %(message)s", stream=sys.stderr)
    sys.path.insert(0, os.getcwd())
    try:
        if (args.tls_cert is None) != (args.tls_key is None):
            raise InvalidInput("--tls-cert and --tls-key go together")
        serve(
            load_function(args.function),
            args.coordinator,
            slots=args.slots,
            name=args.name,
            identity=args.identity,
            capabilities=args.capability,
            processes=args.processes,
            cache=args.cache,
            token=read_token(args.token_file),
            tls_ca=args.tls_ca,
            tls_cert=args.tls_cert,
            tls_key=args.tls_key,
            grace=args.grace,
        )
    except (InvalidInput, DialError, CacheFolderError, ValueError) as e:
        print(f"trot-evaluator: {e}", file=sys.stderr)
        return INVALID_INPUT
    except Refused as e:
        print(f"trot-evaluator: {e}", file=sys.stderr)
        return REFUSED
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The build hook: generates the gRPC stubs of trot's wire protocol from proto/ into the package
while it is built, so that no generated file is committed and the stubs always match the protos
they are built from.

The protos are read from the repository's proto/ folder (../../proto from here), or from the
folder the TROT_PROTO_DIR variable names. The generated modules go in trot_evaluator/_stubs/;
grpcio-tools writes `from trot.v1 import trot_pb2`, an import of the protos' own package path,
which is rewritten to a relative one so that the stubs live inside this package.
"""

import os
import pathlib

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = pathlib.Path(__file__).resolve().parent
PROTO_FILE = "trot/v1/trot.proto"


def proto_folder():
    """The folder holding trot/v1/trot.proto: TROT_PROTO_DIR, or the repository's proto/."""
    folder = pathlib.Path(os.environ.get("TROT_PROTO_DIR") or HERE.parent.parent / "proto")
    if not (folder / PROTO_FILE).is_file():
        raise SystemExit(
            f"no {PROTO_FILE} in {folder}: build trot-evaluator from a trot checkout "
            "(worker/python) or set TROT_PROTO_DIR to trot's proto/ folder"
        )
    return folder


def generate_stubs(protos, out):
    """Runs grpcio-tools' protoc on trot.proto, writing the modules under `out`."""
    from grpc_tools import protoc

    out.mkdir(parents=True, exist_ok=True)
    arguments = [
        "protoc",
        f"-I{protos}",
        f"--python_out={out}",
        f"--grpc_python_out={out}",
        str(protos / PROTO_FILE),
    ]
    if protoc.main(arguments) != 0:
        raise SystemExit(f"generating the gRPC stubs from {protos / PROTO_FILE} failed")
    generated = out / "trot" / "v1"
    for module in generated.glob("*.py"):
        (out / module.name).write_text(
            module.read_text().replace("from trot.v1 import", "from . import")
        )
        module.unlink()
    for folder in (generated, out / "trot"):
        for leftover in folder.iterdir():
            leftover.unlink()
        folder.rmdir()
    (out / "__init__.py").write_text('"""Generated from trot.proto at build time (setup.py)."""\n')


class BuildWithStubs(build_py):
    """build_py, then the stubs generated into the built package."""

    def run(self):
        super().run()
        generate_stubs(proto_folder(), pathlib.Path(self.build_lib) / "trot_evaluator" / "_stubs")


setup(cmdclass={"build_py": BuildWithStubs})

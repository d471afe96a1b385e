#!/usr/bin/env python3
"""Regenerates the committed gRPC stubs from ../../proto (run after changing the proto).

    python generate_stubs.py            # writes src/urmotion/v1/motion_pb2*.py(i)
    python generate_stubs.py OUT_DIR    # writes them under OUT_DIR instead (the drift test)

Needs grpcio-tools at the version pinned in pyproject.toml's `test` extra.
"""
import pathlib
import sys

from grpc_tools import protoc

HERE = pathlib.Path(__file__).resolve().parent
PROTO_ROOT = HERE.parent.parent / "proto"


def generate(out: pathlib.Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    import grpc_tools

    include = pathlib.Path(grpc_tools.__file__).parent / "_proto"
    code = protoc.main([
        "grpc_tools.protoc",
        f"-I{PROTO_ROOT}",
        f"-I{include}",
        f"--python_out={out}",
        f"--pyi_out={out}",
        f"--grpc_python_out={out}",
        str(PROTO_ROOT / "urmotion" / "v1" / "motion.proto"),
    ])
    if code != 0:
        raise SystemExit(f"protoc failed with {code}")


if __name__ == "__main__":
    generate(pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "src")

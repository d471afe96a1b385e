"""Starts the real `urmotion serve` binary on free ports for each test module."""
import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]


def binary() -> str:
    path = os.environ.get("URMOTION_BIN") or str(REPO / "target" / "debug" / "urmotion")
    if not pathlib.Path(path).exists():
        pytest.fail(f"no urmotion binary at {path}: run `cargo build` or set URMOTION_BIN")
    return path


class Server:
    def __init__(self, *extra: str):
        self.process = subprocess.Popen(
            [binary(), "serve", "--http", "127.0.0.1:0", "--grpc", "127.0.0.1:0", *extra],
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
        )
        http = self.process.stdout.readline().strip()
        grpc = self.process.stdout.readline().strip()
        assert http.startswith("urmotion listening on "), http
        assert grpc.startswith("urmotion grpc listening on "), grpc
        self.http = http.removeprefix("urmotion listening on ")
        self.grpc = grpc.removeprefix("urmotion grpc listening on ")

    def close(self) -> None:
        self.process.terminate()
        self.process.wait(timeout=10)


@pytest.fixture
def server():
    s = Server()
    yield s
    s.close()


@pytest.fixture
def client(server):
    from urmotion import Client

    with Client(server.grpc) as c:
        yield c

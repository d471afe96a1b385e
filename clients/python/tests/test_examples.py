"""The examples, run as a user runs them."""
import pathlib
import subprocess
import sys

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def run(name, server, *args):
    return subprocess.run([sys.executable, str(EXAMPLES / name), "--addr", server.grpc, *args],
                          capture_output=True, text=True, timeout=60)


def test_move_and_stream(server):
    out = run("move_and_stream.py", server, "--duration", "1.5")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    samples = [line for line in lines if line.startswith("t=")]
    assert len(samples) > 10
    assert "|e_p|=" in samples[0] and "q=[" in samples[0]
    assert "succeeded" in lines[-1]


def test_move_and_stream_reports_a_refusal(server):
    out = run("move_and_stream.py", server, "--dx", "0.6", "--duration", "0.2")
    assert out.returncode == 2
    assert "joint_speed_limit" in out.stderr


def test_servo_circle(server):
    out = run("servo_circle.py", server, "--period", "3")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "circle done" in out.stdout

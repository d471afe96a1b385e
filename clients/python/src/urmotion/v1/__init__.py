"""Generated gRPC stubs of urmotion.v1 (see generate_stubs.py)."""

"""Placeholder until written."""

def main() -> int:
    raise SystemExit("not yet")

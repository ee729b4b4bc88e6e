"""Protobuf classes generated from schemas/mftool (see scripts/gen_schemas.py)."""

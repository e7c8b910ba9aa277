"""Shared helpers of the log tests: decoding a protobuf MCAP message from its own schema."""

from __future__ import annotations

from collections.abc import Callable

import pytest


def decode_protobuf(schema, data: bytes) -> dict:
    """A protobuf message as a dict, its class built from the MCAP schema (a FileDescriptorSet)."""
    from google.protobuf import descriptor_pb2, descriptor_pool, json_format, message_factory

    pool = descriptor_pool.DescriptorPool()
    for file in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(file)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
    return json_format.MessageToDict(cls.FromString(data))


@pytest.fixture
def decode() -> Callable[..., dict]:
    return decode_protobuf

"""Random, fully populated ROS messages and a plain-data view of them for comparison.

Works on rclpy's generated classes through their SLOT_TYPES, so every field of
every nested type is filled; float32 values are exactly representable so that
decoded values compare equal.
"""

from __future__ import annotations

import importlib
import random
from typing import Any

import numpy as np
from rosidl_parser.definition import (
    AbstractNestedType,
    AbstractString,
    AbstractWString,
    Array,
    BasicType,
    BoundedSequence,
    NamespacedType,
)

_INT_RANGES = {
    'int8': (-128, 127), 'uint8': (0, 255), 'int16': (-2**15, 2**15 - 1), 'uint16': (0, 2**16 - 1),
    'int32': (-2**31, 2**31 - 1), 'uint32': (0, 2**32 - 1), 'int64': (-2**63, 2**63 - 1),
    'uint64': (0, 2**64 - 1), 'octet': (0, 255), 'char': (0, 127), 'byte': (0, 255),
}


def message_class(msgtype: str) -> type:
    """'pkg/msg/Type' -> the generated Python class."""
    package, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def _scalar(rng: random.Random, typename: str) -> Any:
    if typename in _INT_RANGES:
        low, high = _INT_RANGES[typename]
        return rng.randint(low, high)
    if typename == 'boolean':
        return rng.random() < 0.5
    if typename == 'float':
        return float(np.float32(rng.uniform(-1e3, 1e3)))
    if typename in ('double', 'long double'):
        return rng.uniform(-1e6, 1e6)
    raise ValueError(f'unsupported basic type {typename}')


def _value(rng: random.Random, slot: Any) -> Any:
    if isinstance(slot, BasicType):
        return _scalar(rng, slot.typename)
    if isinstance(slot, (AbstractString, AbstractWString)):
        length = rng.randint(0, min(12, getattr(slot, 'maximum_size', 12)))
        return ''.join(rng.choice('abcdefghijklmnopqrstuvwxyz_/0123456789') for _ in range(length))
    if isinstance(slot, NamespacedType):
        return random_message(message_class('/'.join(slot.namespaced_name())), rng)
    if isinstance(slot, AbstractNestedType):
        if isinstance(slot, Array):
            size = slot.size
        else:
            size = rng.randint(0, min(5, slot.maximum_size if isinstance(slot, BoundedSequence) else 5))
        values = [_value(rng, slot.value_type) for _ in range(size)]
        if isinstance(slot.value_type, BasicType) and slot.value_type.typename in ('octet', 'byte'):
            return bytes(values)
        return values
    raise ValueError(f'unsupported slot {slot!r}')


def random_message(cls: type, rng: random.Random) -> Any:
    """An instance of ``cls`` with every field set to a random value."""
    msg = cls()
    for name, slot in zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES):
        setattr(msg, name, _value(rng, slot))
    return msg


def to_plain(value: Any) -> Any:
    """Nested dicts/lists of Python scalars for an rclpy or rosbags message."""
    if hasattr(value, 'get_fields_and_field_types'):
        return {name: to_plain(getattr(value, name)) for name in value.get_fields_and_field_types()}
    if hasattr(value, '__dataclass_fields__'):
        return {
            name: to_plain(getattr(value, name))
            for name in value.__dataclass_fields__
            if not name.startswith('__') and not name.isupper()
        }
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)) or type(value).__name__ == 'array':
        return [to_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value

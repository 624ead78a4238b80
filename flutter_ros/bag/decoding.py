"""Decoding a channel's CDR messages: with rclpy when the type is installed with the recorded RIHS01 hash,
otherwise with ``mcap_ros2``'s public :class:`mcap_ros2.decoder.DecoderFactory` from the schema embedded in
the file; a channel neither can decode gets the reason."""

from __future__ import annotations

import importlib
import re
from collections.abc import Callable
from typing import Any

from mcap.exceptions import McapError
from mcap.records import Channel, Schema
from mcap_ros2.decoder import DecoderFactory

from flutter_ros.bag.errors import SchemaError
from flutter_ros.bag.schema import split_type_name, type_hash

__all__ = ["Decoder"]

_SERVICE_SEPARATOR = re.compile(r"^---\s*$", re.MULTILINE)

#: What mcap_ros2's schema parser raises on text it cannot turn into a decoder (its own parse error
#: class lives in a private module; those are recognised by their module in :func:`_dynamic_decoder`)
_SCHEMA_PARSE_ERRORS = (McapError, ValueError, KeyError, IndexError, NotImplementedError)


class Decoder:
    """Decodes the messages of one channel, or knows why it cannot.

    :attr:`function` maps a message's CDR bytes to the message object (None if the channel cannot be
    decoded, :attr:`reason` then says why).

    Parameters
    ----------
    schema : mcap.records.Schema or None
        The channel's schema record (None: the file has none for it); only ``ros2msg`` and ``ros2idl``
        schemas of ``cdr`` channels are decoded.
    channel : mcap.records.Channel
        The channel; its ``topic_type_hash`` metadata (RIHS01) decides whether an installed type may
        be used (it must match the recorded hash, when both are known).
    factory : mcap_ros2.decoder.DecoderFactory
        Builds a decoder from the embedded ``ros2msg`` text when the type is not installed (one factory
        per file: it caches decoders by schema id, which is unique within a file only).
    """

    def __init__(self, schema: Schema | None, channel: Channel, factory: DecoderFactory) -> None:
        self.reason = ""
        self.function: Callable[[bytes], Any] | None = None
        if schema is None or channel.message_encoding != "cdr" or schema.encoding not in ("ros2msg", "ros2idl"):
            encoding = schema.encoding if schema else "no schema"
            self.reason = f"message encoding {channel.message_encoding!r} with schema {encoding!r}"
            return
        self.function = self._rclpy(schema.name, channel.metadata.get("topic_type_hash", ""))
        if self.function is None:
            self.function = self._dynamic(schema, channel, factory)

    @staticmethod
    def _rclpy(type_name: str, recorded_hash: str) -> Callable[[bytes], Any] | None:
        try:
            package, namespace, name = split_type_name(type_name)
            installed_hash = type_hash(type_name)
        except SchemaError:
            return None
        if recorded_hash and installed_hash and recorded_hash != installed_hash:
            return None  # the installed type differs from the recorded one: trust the embedded schema
        try:
            from rclpy.serialization import deserialize_message

            message_class = getattr(importlib.import_module(f"{package}.{namespace}"), name)
        except (ImportError, AttributeError):
            return None
        return lambda data: deserialize_message(data, message_class)

    def _dynamic(self, schema: Schema, channel: Channel, factory: DecoderFactory) -> Callable[[bytes], Any] | None:
        if schema.encoding != "ros2msg":
            self.reason = f"{schema.encoding} schema for {schema.name} and the type is not installed"
            return None
        if _SERVICE_SEPARATOR.search(schema.data.decode("utf-8", errors="replace")):
            self.reason = f"schema of {schema.name} is service/action text ('---'), not a message definition"
            return None
        try:
            function = _dynamic_decoder(factory, schema, channel)
        except _SCHEMA_PARSE_ERRORS as err:
            self.reason = f"schema of {schema.name} does not parse: {err}"
            return None
        if function is None:
            self.reason = f"mcap_ros2 has no decoder for {schema.name}"
        return function


def _dynamic_decoder(factory: DecoderFactory, schema: Schema, channel: Channel) -> Callable[[bytes], Any] | None:
    """mcap_ros2's decoder for a ``ros2msg`` schema; its parser's own errors become ValueError."""
    try:
        return factory.decoder_for(channel.message_encoding, schema)
    except _SCHEMA_PARSE_ERRORS:
        raise
    except Exception as err:
        if not type(err).__module__.startswith("mcap_ros2."):
            raise
        raise ValueError(f"{type(err).__name__}: {err}") from err

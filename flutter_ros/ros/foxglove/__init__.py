"""Foxglove's WebSocket protocol served by the nodes themselves (foxglove-sdk): the sim's topics, commands and
parameters (:mod:`.sim`), the replay's topics and playback controls (:mod:`.replay`); docs/node.md, "Foxglove"."""

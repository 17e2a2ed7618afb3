"""Layer 9, online: PMKE as a streaming controller (``controller``), on a path pushed as it arrives (``pushed``)."""

from pmke.online.controller import Command, Controller
from pmke.online.pushed import PushedPath, StreamError

__all__ = ["Command", "Controller", "PushedPath", "StreamError"]

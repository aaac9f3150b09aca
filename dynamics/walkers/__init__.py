"""Planar hybrid walkers: the Anthropomorphic Walker (ch. 3) and the Kneed Walker (ch. 4)."""

from dynamics.walkers.anthropomorphic import AnthropomorphicParams, AnthropomorphicWalker
from dynamics.walkers.base import PlanarWalker
from dynamics.walkers.kneed import KneedParams, KneedWalker

__all__ = ["AnthropomorphicParams", "AnthropomorphicWalker", "KneedParams", "KneedWalker", "PlanarWalker"]

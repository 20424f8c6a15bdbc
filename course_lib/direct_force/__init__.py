"""Assignment 05, direct force control (`df` in the notebook); the module is `scenes.py` (split next)."""

from .scenes import *  # noqa: F401,F403

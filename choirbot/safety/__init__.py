"""Safety level: a filter node per robot that keeps it clear of every robot it senses
(:class:`SafetyFilter`; the math is :mod:`choirbot.core.safety`)."""

from choirbot.safety.safety_filter import SAFETY_PREFIX, SafetyFilter

__all__ = ["SAFETY_PREFIX", "SafetyFilter"]

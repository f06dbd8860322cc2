"""Safety level: a filter node per robot that keeps it clear of every robot it senses
(:class:`SafetyFilter`; the math is :mod:`choirbot.core.safety`), and a watchdog on each
robot that stops it when its commands stop (:class:`CommandWatchdog`)."""

from choirbot.safety.safety_filter import SafetyFilter
from choirbot.safety.watchdog import CommandWatchdog

__all__ = ["CommandWatchdog", "SafetyFilter"]

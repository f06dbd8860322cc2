"""Safety level: a filter node per robot that keeps it clear of every robot it senses
(:class:`SafetyFilter`; the math is :mod:`choirbot.core.safety`), and a watchdog on each
robot that stops it when its commands stop (:class:`CommandWatchdog`; a flyer's lands
it: :class:`FlyerWatchdog`)."""

from choirbot.safety.safety_filter import SafetyFilter
from choirbot.safety.watchdog import CommandWatchdog, FlyerWatchdog

__all__ = ["CommandWatchdog", "FlyerWatchdog", "SafetyFilter"]

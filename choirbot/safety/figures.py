"""The kinds of figures the safety nodes hand over to their run
(:func:`choirbot.ros.figures.hand_over`)."""

#: What each safety filter did, by agent.
SAFETY_FILTER = "safety filter"
#: What each robot's watchdog did, by robot.
WATCHDOG = "watchdog counts"

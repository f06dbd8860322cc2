"""The kinds of figures the simulator hands over to its run
(:func:`choirbot.ros.figures.hand_over`). A module of its own: the runner reads them
without loading the simulator (pybullet)."""

#: The lockstep steps each robot was late for, by robot.
LATE_STEPS = "lockstep late steps"
#: A paced run's pace: its target (sim s per wall s) and where its clock was on the
#: wall clock (:class:`choirbot.core.pace.PaceLog`).
PACE = "pace"
#: The robots' contacts: clock steps with any contact, pairs in contact summed over
#: steps, and distinct pairs that ever touched.
CONTACTS = "contacts"
#: Each flyer's flight: the phases it went through, (sim time, phase), by robot, and the
#: physics steps in which a motor's thrust was clamped.
FLIGHT = "flight"

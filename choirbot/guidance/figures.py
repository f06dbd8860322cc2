"""The kinds of figures the guidance nodes hand over to their run
(:func:`choirbot.ros.figures.hand_over`): the guidance's own, so that the layer below
knows nothing of them."""

#: Each agent's rounds: how many its law gave a usable input for, how many it held and why.
HELD_STEPS = "held steps"
#: The neighbours' messages each agent dropped, by agent, then by the neighbour's
#: topic, then by reason (forged, replayed, unsigned, invalid, ...: docs/faults.md).
REJECTED = "rejected messages"
#: As it happens, the first time an agent's law gives no usable input, or raises (by
#: "agent_i reason": the agent, the reason, what it gave or raised, the sim time), so
#: that the run says so at once.
LAW_HOLDS = "law holds"
#: ... and when an agent's law has given no usable input in any round of its first
#: ``LAW_FAILING_S`` (by agent: what it gave, or raised, and the sim time of that round):
#: the run ends once every agent's has.
LAW_FAILING = "law failing"
#: Each agent's part in each solve of an optimisation law, by "agent_i solve s"
#: (:mod:`choirbot.guidance.optimization`): its rounds, and what the law adds.
SOLVES = "solves"
#: What an optimisation law's code outside its solves got wrong (an answer it could
#: not take, a service that did not answer), by "agent_i at t = T s".
LAW_ERRORS = "law errors"
#: What an optimisation law reports of its own work as its node stops, by agent (an
#: MPC's QP times: :meth:`choirbot.guidance.OptimizationGuidance.law_figures`).
LAW_FIGURES = "law figures"
#: A task table's lists, by "label L", and the tasks served, by "task q" (the robot,
#: and the sim time its report was for).
TASKS = "tasks"

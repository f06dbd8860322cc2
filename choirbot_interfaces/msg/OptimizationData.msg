# One agent's contribution to a round of a distributed optimisation (a solve).
# Sent to its out-neighbours every round; never pickled, always this fixed layout.

# Id of the sending agent (0..N-1).
int32 sender
# Which solve this is: the newest the sender knows of (for a task assignment, the
# task table's label, PositionTaskArray.label, it solves for).
uint32 solve
# The round the solve begins at (every agent begins it at the same round).
uint64 start
# Exchange round: the control tick this data belongs to (from the shared clock);
# round - start is the round of the solve.
uint64 round
# When the data was sent (sender's clock; sim time when use_sim_time is set).
builtin_interfaces/Time stamp
# Shape of the payload array (row-major), e.g. a basis of m columns and their costs: [m, 2].
uint32[] shape
# The data itself.
float64[] payload

# One agent's contribution to a round of a distributed optimisation (a solve).
# Sent to its out-neighbours; never pickled, always this fixed layout.

# Id of the sending agent (0..N-1).
int32 sender
# Which solve this is: the task table's label (PositionTaskArray.label) it solves for.
uint32 solve
# The round of that solve (0, 1, ...).
uint32 round
# When the data was sent (sender's clock; sim time when use_sim_time is set).
builtin_interfaces/Time stamp
# Shape of the payload array (row-major), e.g. a basis of m columns of 3 numbers: [m, 3].
uint32[] shape
# The data itself.
float64[] payload

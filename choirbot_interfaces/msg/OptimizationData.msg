# One agent's contribution to a round of a distributed optimisation (a solve).
# Sent to its out-neighbours every round; never pickled, always this fixed layout.

# Id of the sending agent (0..N-1).
int32 sender
# The solve this payload is a round of (0: none begun yet). For a task assignment, the
# task table's label (PositionTaskArray.label) it solves for.
uint32 solve
# The round the newest solve (below) begins at: every agent begins it at that round.
uint64 start
# Exchange round: the control tick this data belongs to (from the shared clock).
uint64 round
# The newest solve the sender knows of (it may not have begun).
uint32 newest
# When the data was sent (sender's clock; sim time when use_sim_time is set).
builtin_interfaces/Time stamp
# Shape of the payload array (row-major), e.g. a basis of m columns and their costs: [m, 2].
uint32[] shape
# The data itself.
float64[] payload

# Authentication (docs/faults.md#authenticated-team-messages): a number that grows with
# every message its sender sends, and HMAC-SHA256 under the team's key of the topic's
# name and every byte of the serialized message before the tag (the 4-byte encapsulation
# left out). All zero: unsigned (a run without a team key).
uint64 sequence
uint8[32] tag

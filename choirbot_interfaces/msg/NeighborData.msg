# One agent's contribution to a round of neighbour exchange.
# Sent by the Communicator; never pickled, always this fixed layout.

# Id of the sending agent (0..N-1).
int32 sender
# Id of the intended recipient, or -1 for every out-neighbour.
int32 recipient -1
# Exchange round: the control tick this data belongs to (from the shared clock).
uint64 round
# When the data was sent (sender's clock; sim time when use_sim_time is set).
builtin_interfaces/Time stamp
# Shape of the payload array (row-major); empty means a flat vector.
uint32[] shape
# The data itself, e.g. a position [x, y, z] in metres.
float64[] payload

# Authentication (docs/faults.md#authenticated-team-messages): a number that grows with
# every message its sender sends, and HMAC-SHA256 under the team's key of the topic's
# name and every byte of the serialized message before the tag (the 4-byte encapsulation
# left out). All zero: unsigned (a run without a team key).
uint64 sequence
uint8[32] tag

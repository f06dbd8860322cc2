# A geometry_msgs/Vector3 that one node of an agent sends the next on the way to its
# robot (a guidance's velocity to its controller, a command to the robot's watchdog),
# signed: its fields are a Vector3's, in a Vector3's order, so its bytes start as the
# Vector3's do, and a reader of Vector3 bytes reads it unchanged.
float64 x
float64 y
float64 z

# Authentication (docs/faults.md#authenticated-team-messages): a number that grows with
# every message its sender sends, and HMAC-SHA256 under the team's key of the topic's
# name and every byte of the serialized message before the tag (the 4-byte encapsulation
# left out). All zero: unsigned (a run without a team key).
uint64 sequence
uint8[32] tag

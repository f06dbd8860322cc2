# A crazyflie_interfaces/FullState setpoint that a flyer's controller sends its
# watchdog, signed: its fields are a FullState's, in its order, so its bytes start as
# the FullState's do.
std_msgs/Header header
geometry_msgs/Pose pose
geometry_msgs/Twist twist
geometry_msgs/Vector3 acc

# Authentication (docs/faults.md#authenticated-team-messages): a number that grows with
# every message its sender sends, and HMAC-SHA256 under the team's key of the topic's
# name and every byte of the serialized message before the tag (the 4-byte encapsulation
# left out). All zero: unsigned (a run without a team key).
uint64 sequence
uint8[32] tag

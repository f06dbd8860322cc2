# A geometry_msgs/TwistStamped that one node of an agent sends the next on the way to
# its robot (a controller's command to the robot's watchdog or safety filter), signed:
# its fields are a TwistStamped's, in its order, so its bytes start as the TwistStamped's.
std_msgs/Header header
geometry_msgs/Twist twist

# Authentication (docs/faults.md#authenticated-team-messages): a number that grows with
# every message its sender sends, and HMAC-SHA256 under the team's key of the topic's
# name and every byte of the serialized message before the tag (the 4-byte encapsulation
# left out). All zero: unsigned (a run without a team key).
uint64 sequence
uint8[32] tag

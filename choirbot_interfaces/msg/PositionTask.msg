# A task at a position, as ChoiRbot's PositionTask: served by driving a robot there.

# Where (x, y) in metres, in the team's world frame.
float64[] coordinates
# Its slot among the open tasks (0..N-1; a served task's slot goes to a new one).
uint32 id
# Its number among every task the table ever issued (never reused).
uint32 seq_num

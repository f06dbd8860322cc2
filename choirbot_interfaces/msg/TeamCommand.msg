# The commands of several robots, in one message: what a group of agents (the groups
# layout) sends the simulator each step, in place of a command per robot on each
# robot's own topic.

# Each robot's name (its namespace).
string[] names
# How many numbers each robot's command has: as its model's codec reads the robot's
# standard command (a TurtleBot3's v and w, an integrator's x and y).
uint32 width
# The commands' numbers, robot after robot (width per robot, in the order of names).
float64[] values

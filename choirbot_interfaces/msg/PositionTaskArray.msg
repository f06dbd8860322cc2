# The open tasks a robot may serve, as ChoiRbot's PositionTaskArray.

PositionTask[] tasks
# How many tasks are open in all (some may not be this robot's to serve).
uint32 all_tasks_count
# Which issue of the table's list this is (it grows each time the list changes).
uint32 label

"""Ways to watch a team: the pybullet window, a live Foxglove server, RViz markers and
the video of a run. Each draws a :class:`choirbot.core.view.TeamView`."""

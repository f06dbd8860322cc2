"""An agent's pipeline (choirbot.core.pipeline): its stages, their topics, which outputs
are signed, and its nodes' remappings, for each robot model; no ROS."""

from choirbot.core.pipeline import AgentPipeline, Stage
from choirbot.core.robots import CRAZYFLIE, DOUBLE_INTEGRATOR, SINGLE_INTEGRATOR, TURTLEBOT3_BURGER


def test_a_turtlebot3_behind_a_filter_and_a_watchdog_passes_each_stage_signed_but_the_last():
    p = AgentPipeline.of(TURTLEBOT3_BURGER, "velocity", controller=True, safety=True, watchdog=True)
    assert p.stages == (
        Stage("guidance", "velocity", "velocity", signed=True),
        Stage("controller", "cmd_vel", "cmd_vel_des", signed=True),
        Stage("safety", "cmd_vel", "cmd_vel_agent", signed=True),
        Stage("watchdog", "cmd_vel", "cmd_vel", signed=False),
    )
    assert (p.input_of("guidance"), p.input_of("safety"), p.input_of("watchdog")) == (None, "cmd_vel_des",
                                                                                        "cmd_vel_agent")  # fmt: skip
    assert p.remaps("agent_0", "agent_0") == {"controller": ["cmd_vel:=cmd_vel_des"],
                                              "safety": ["cmd_vel:=cmd_vel_agent"]}  # fmt: skip


def test_a_flyer_s_filter_sits_before_its_controller_and_its_robot_has_a_name_of_its_own():
    p = AgentPipeline.of(CRAZYFLIE, "acceleration", controller=True, safety=True, watchdog=True)
    assert p.roles == ("guidance", "safety", "controller", "watchdog")
    assert p.input_of("safety") == "acceleration_des" and p.stage("safety").gives == "acceleration"
    assert p.remaps("agent_2", "cf2", CRAZYFLIE.stop_services) == {
        "guidance": ["acceleration:=acceleration_des"],
        "controller": ["cmd_full_state:=cmd_full_state_agent"],
        "watchdog": ["cmd_full_state:=/cf2/cmd_full_state", "notify_setpoints_stop:=/cf2/notify_setpoints_stop",
                     "land:=/cf2/land"],
        "safety": ["sensed_robots:=/cf2/sensed_robots"],
    }  # fmt: skip
    without = AgentPipeline.of(CRAZYFLIE, "velocity", controller=True, safety=False, watchdog=False)
    assert without.remaps("agent_2", "cf2", CRAZYFLIE.stop_services) == {
        "controller": ["cmd_full_state:=/cf2/cmd_full_state"]  # no watchdog: no services of its own to call
    }


def test_an_integrator_is_its_guidance_alone_or_filtered():
    alone = AgentPipeline.of(SINGLE_INTEGRATOR, "velocity", controller=False, safety=False, watchdog=False)
    assert alone.stages == (Stage("guidance", "velocity", "velocity", signed=False),) and alone.last.role == "guidance"
    assert alone.remaps("agent_0", "agent_0") == {} and alone.stage("safety") is None
    filtered = AgentPipeline.of(DOUBLE_INTEGRATOR, "acceleration", controller=False, safety=True, watchdog=False)
    assert [(s.role, s.to, s.signed) for s in filtered.stages] == [("guidance", "acceleration_des", True),
                                                                   ("safety", "acceleration", False)]  # fmt: skip

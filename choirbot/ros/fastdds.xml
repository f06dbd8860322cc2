<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The toolbox's Fast DDS profile (choirbot/ros/qos.py, use_toolbox_dds_profile): the
  toolbox's processes load it unless FASTRTPS_DEFAULT_PROFILES_FILE names another.

  A reliable reader that missed samples (a recorder or a neighbour starved of CPU
  for a moment, its shared-memory queue full) asks for them again only when the
  writer's next heartbeat comes, and delivers nothing of that writer until then.
  Fast DDS sends one every 3 s by default; every 0.25 s here. Only the timing
  changes (more heartbeats and acknowledgements): any ROS 2 node matches these
  writers as before.

  Likewise a participant whose first announcements another missed (both starting at
  once, on a busy machine) was found only at its next one, 3 s later by default: a
  third to a half of the flagship's start-ups took 3.6-3.9 s instead of 0.7-0.9 s
  (docs/speed.md). Every 0.5 s here.

  The participant's lease stays Fast DDS's 20 s: with 2 s, which would tell a dead
  process from a slow one by discovery alone, the runner's process was seen to hang
  in Fast DDS 2.14 (a lease check deadlocked against a timer being recreated:
  eProsima/Fast-DDS#6502). The team's links carry their own liveliness instead
  (choirbot/ros/qos.py, TEAM_QOS).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="choirbot_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="choirbot_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>250000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>

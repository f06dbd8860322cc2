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
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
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

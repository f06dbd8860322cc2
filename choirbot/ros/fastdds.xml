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

  On one machine (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, every run here), a
  participant announces itself only to the discovery ports of participant ids 0 to 31
  on 127.0.0.1 (rmw_fastrtps's UDP transport, maxInitialPeersRange 32), and the ids
  are given out machine-wide, across domains: two participants whose ids are both 32
  or more never found each other. A team of more than 32 processes (grid24_tight per
  node: 74) then ran with agents that never heard their neighbours, and runs side by
  side (the suite's four workers, the soak) pushed a small team's ids past 31. This
  UDP transport announces to ids 0 to 119 (Fast DDS's port layout has room for 120 a
  domain); its announcements cost each participant 120 datagrams every 0.5 s, on
  loopback. rmw adds its own transports as before.

  The participant's lease stays Fast DDS's 20 s: with 2 s, which would tell a dead
  process from a slow one by discovery alone, the runner's process was seen to hang
  in Fast DDS 2.14 (a lease check deadlocked against a timer being recreated:
  eProsima/Fast-DDS#6502). The team's links carry their own liveliness instead
  (choirbot/ros/qos.py, TEAM_QOS).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>choirbot_udp</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>120</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="choirbot_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>choirbot_udp</transport_id>
        </userTransports>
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

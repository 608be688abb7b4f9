<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for the nodes `tnet graph` starts (FASTRTPS_DEFAULT_PROFILES_FILE, unless the
  user has set one). Only the writers' heartbeat period changes, 3 s -> 50 ms: a reliable reader
  acknowledges what it got when a heartbeat asks, so at the end of a run the physics node's wait
  for every reader's acknowledgement (nothing sent may be lost when it exits) took up to 3 s.
  QoS (reliability, durability, depth) still comes from the code.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <publisher profile_name="tethered_net_sim_publisher" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </heartbeatPeriod>
      </times>
    </publisher>
  </profiles>
</dds>

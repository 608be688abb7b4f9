<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for the nodes `tnet graph` starts (FASTRTPS_DEFAULT_PROFILES_FILE, unless the
  user has set one). Two timings change, both measured (docs/performance.md):
  - participants announce themselves for 3 s at start-up, not 0.5 s (below);
  - writers send a heartbeat every 50 ms, not 3 s: a reliable reader acknowledges what it got
    when a heartbeat asks, so at the end of a run the physics node's wait for every reader's
    acknowledgement (nothing sent may be lost when it exits) took up to 3 s.
  QoS (reliability, durability, depth) still comes from the code.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <!-- Discovery: a participant announces itself 5 times 100 ms apart, then every 3 s. Nodes
         started together sometimes miss each other's first burst, and the lockstep start then
         waited for the next announcement: 3 s, in about half the runs. Announcing 30 times
         (3 s) closes that gap. -->
    <participant profile_name="tethered_net_sim_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>30</count>
              <period>
                <sec>0</sec>
                <nanosec>100000000</nanosec>
              </period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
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

<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of uav_dmpc runs (used unless FASTRTPS_DEFAULT_PROFILES_FILE is set):
     - more, faster initial announcements: a process that joins late is discovered in ~0.1 s, not ~2.5 s;
     - a writer heartbeat every 0.1 s (half a tick), not 3 s: a reliable reader that missed samples (a lost
       packet, a frozen process) asks for them again within 0.1 s. Reliable delivery is in order, so until
       then it holds back every newer plan too: a 3 s repair is 15 ticks flown blind. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="uav_dmpc_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>20</count>
            <period><nanosec>50000000</nanosec></period>
          </initialAnnouncements>
          <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          <leaseDuration><sec>10</sec></leaseDuration>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="uav_dmpc_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>

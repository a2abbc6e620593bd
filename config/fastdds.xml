<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of uav_dmpc runs: more, faster initial announcements so a process that joins
     late is discovered in ~0.1 s instead of ~2.5 s. Used unless FASTRTPS_DEFAULT_PROFILES_FILE is set. -->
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
</profiles>

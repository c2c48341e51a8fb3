<?xml version="1.0" encoding="UTF-8" ?>
<!--
  A participant that the others take for gone 2 s after it stops announcing
  itself (Fast DDS's default lease is 20 s), for the tests that SIGKILL a
  process and wait for DDS to notice (ros_harness.SHORT_LEASE).
  Fast DDS XML profiles: leaseDuration, leaseAnnouncement (discovery_config).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="short_lease" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseDuration>
              <sec>2</sec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>250000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>

<?xml version="1.0" encoding="UTF-8" ?>
<!-- Same-host DDS with shared memory: the vehicle simulator and Otolith on one machine. Fast DDS's
     shared-memory transport carries the data between Fast DDS participants on this host; UDPv4 on
     127.0.0.1 (unicast discovery, no multicast) carries discovery and talks to other vendors'
     participants (Cyclone DDS does not speak Fast DDS's shared memory). Nothing leaves the
     machine. Measured against dds-loopback.xml in docs/results/benchmarks.md#dds-profiles. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>otolith_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>otolith_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="otolith_loopback" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>otolith_shm</transport_id>
        <transport_id>otolith_udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <metatrafficUnicastLocatorList><locator/></metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
    </rtps>
  </participant>
</profiles>

<?xml version="1.0" encoding="UTF-8" ?>
<!-- Loopback-only DDS: UDPv4 on 127.0.0.1, unicast discovery, no multicast, no shared memory.
     Used by the default configuration, the demo and the tests, so nothing leaves the machine.
     A rig switches to its network by pointing dds.profile_file at its own profile (docs/guide/rig.md). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>otolith_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="otolith_loopback" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>otolith_udp_loopback</transport_id></userTransports>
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

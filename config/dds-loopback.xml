<?xml version="1.0" encoding="UTF-8" ?>
<!-- This computer's DDS over UDPv4 on 127.0.0.1 only, no shared memory: the tests' profile and the
     latency measurements'. Nothing the server sends leaves the machine (its sockets are bound to
     127.0.0.1). Discovery as in dds-same-host-shm.xml, the default, which explains it: stock
     Cyclone DDS nodes on this computer are found through the SPDP multicast group; stock Fast DDS
     nodes only where the computer has no network interface up (they announce no loopback
     address otherwise: the default's shared memory reaches them). A rig with other computers:
     dds-rig.xml (docs/guide/rig.md#3-dds-on-the-rigs-network). -->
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
        <!-- The standard SPDP group; port 0: the standard port of the domain, 7400 + 250 × domain. -->
        <metatrafficMulticastLocatorList>
          <locator><udpv4><address>239.255.0.1</address></udpv4></locator>
        </metatrafficMulticastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
    </rtps>
  </participant>
</profiles>

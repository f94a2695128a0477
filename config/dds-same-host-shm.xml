<?xml version="1.0" encoding="UTF-8" ?>
<!-- This computer's DDS, the default (config/otolith.yaml): Fast DDS shared memory and UDPv4 on
     127.0.0.1. Nothing the server sends leaves the machine (its sockets are bound to 127.0.0.1,
     shared memory is this host's). It finds the DDS participants on this computer as they come,
     with their stock configuration (docs/guide/installing.md, "DDS: who finds whom";
     tests/integration/stock_peer_test.cpp, on a namespace shaped like a networked computer):
     - Fast DDS (rmw_fastrtps, a Fast DDS simulator) on a computer with a network announces only
       its network addresses and shared memory, and this transport may not use a network address:
       shared memory is what carries it (Fast DDS 2.9). Its segments are files in /dev/shm that
       both processes must write: the same user, or see the guide for a node run by another user.
       On a computer with loopback only it is also reached over UDP (initialPeersList: the unicast
       ports of participant indices 0..31).
     - Cyclone DDS (rmw_cyclonedds without CYCLONEDDS_URI) picks one interface by itself, a
       network one when the computer has one, takes random unicast ports and announces itself
       only by multicast to 239.255.0.1 on that interface. So the server also listens on that SPDP
       group (metatrafficMulticastLocatorList): the host delivers the node's multicast to it, and
       the two then talk over loopback and the node's multicast locators, which stay on this host.
       A Cyclone node started before the server is found at its next announcement (every 8 s with
       Cyclone 0.10, seen in its trace).
     dds-loopback.xml is the same without shared memory (the tests, the latency measurements).
     A rig with other computers uses a profile for its network instead (dds-rig.xml). Measured
     against dds-loopback.xml in docs/results/benchmarks.md#dds-profiles. -->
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

<?xml version="1.0" encoding="UTF-8" ?>
<!-- DDS on a rig's network: the server and the vehicle model, ROS 2 nodes or the platform's
     controller on other computers. Copy or edit, replace 192.0.2.10 (a documentation address,
     on no network) by this computer's address on the rig network, then set in otolith.yaml
       dds: {profile_file: dds-rig.xml, profile: otolith_rig, domain: <the rig's domain>}
     (docs/guide/installing.md, "A rig with other computers").

     - UDPv4 on the rig's interface and on loopback only: nothing is sent on, or received from,
       any other network (Wi-Fi, the building's LAN). Keep the rig network to the rig: DDS here has
       no authentication, and whoever can send to it can send the server vehicle states.
     - Discovery is Fast DDS's standard one, multicast to 239.255.0.1 on those interfaces, so stock
       ROS 2 nodes (rmw_fastrtps, rmw_cyclonedds without a configuration) and Fast DDS or Cyclone
       simulators on the rig network find the server, and it finds them, with nothing configured
       on their side (Cyclone picks its one interface by itself: the rig's, if that is the
       computer's only network). tests/integration/stock_peer_test.cpp checks this profile between
       two network namespaces against a stock Cyclone DDS node.
     - A network that does not carry multicast (some managed switches): uncomment initialPeersList
       and list every other computer's address; each of them needs the server's address in its
       own peer list (Cyclone: Discovery/Peers; Fast DDS: initialPeersList). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>otolith_udp_rig</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>192.0.2.10</address>  <!-- this computer on the rig network: replace -->
        <address>127.0.0.1</address>   <!-- the DDS participants on this computer -->
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="otolith_rig" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>otolith_udp_rig</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <!--
      <builtin>
        <initialPeersList>
          <locator><udpv4><address>192.0.2.20</address></udpv4></locator>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
      -->
    </rtps>
  </participant>
</profiles>

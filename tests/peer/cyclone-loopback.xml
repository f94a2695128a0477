<?xml version="1.0" encoding="UTF-8" ?>
<!-- Cyclone DDS 0.10 configuration for the test peer: loopback only (127.0.0.1), unicast
     discovery, no multicast, so nothing leaves the machine. Pass it with
       CYCLONEDDS_URI=file:///path/to/cyclone-loopback.xml
     Discovery goes to the SPDP unicast ports of participant indices 0..MaxAutoParticipantIndex-1
     (here 0..31) on 127.0.0.1, port 7400 + 250*domain + 10 + 2*index: the same ports Fast DDS's
     loopback profile listens on and sends to (indices 0..31, maxInitialPeersRange 32). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface address="127.0.0.1" multicast="false"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
      <Peers>
        <Peer Address="127.0.0.1"/>
      </Peers>
    </Discovery>
    <!-- To see what Cyclone does (configuration, discovery), uncomment:
    <Tracing>
      <Verbosity>config</Verbosity>
      <OutputFile>stderr</OutputFile>
    </Tracing>
    -->
  </Domain>
</CycloneDDS>

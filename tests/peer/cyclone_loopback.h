/* The Cyclone DDS configuration both Cyclone peers use when CYCLONEDDS_URI is not set: the same
 * content as tests/peer/cyclone-loopback.xml (loopback only, unicast discovery of 127.0.0.1).
 */
#ifndef OTOLITH_CYCLONE_LOOPBACK_H
#define OTOLITH_CYCLONE_LOOPBACK_H

static const char* const loopback_config =
    "<CycloneDDS><Domain id=\"any\">"
    "<General><Interfaces><NetworkInterface address=\"127.0.0.1\" multicast=\"false\"/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General>"
    "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>"
    "<Peers><Peer Address=\"127.0.0.1\"/></Peers></Discovery>"
    "</Domain></CycloneDDS>";

#endif

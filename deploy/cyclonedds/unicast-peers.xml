<?xml version="1.0" encoding="UTF-8"?>
<!-- Unicast-peers template: no multicast at all (clusters, clouds, Wi-Fi); every process
     lists the coordinator's host (and, for client queries, any host it talks to) as a peer.
     Replace the interface and the addresses. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="eth0"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>100</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="coordinator.lab.example"/>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>

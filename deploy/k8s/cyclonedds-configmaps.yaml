# Cyclone DDS configs mounted at /etc/perch/cyclonedds.xml. Both: the pod's own interface
# (autodetermine: eth0 in a pod), no multicast, ParticipantIndex auto (several processes per
# pod, e.g. a `kubectl exec ... perch status` beside the coordinator, get their own ports).
apiVersion: v1
kind: ConfigMap
metadata:
  name: perch-cyclonedds-coordinator
data:
  # The coordinator lists no workers: it answers every participant whose discovery reaches
  # it. 127.0.0.1 lets a client exec'd into its pod find it.
  cyclonedds.xml: |
    <?xml version="1.0" encoding="UTF-8"?>
    <CycloneDDS xmlns="https://cdds.io/config">
      <Domain id="any">
        <General>
          <Interfaces>
            <NetworkInterface autodetermine="true"/>
          </Interfaces>
          <AllowMulticast>false</AllowMulticast>
        </General>
        <Discovery>
          <ParticipantIndex>auto</ParticipantIndex>
          <MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
          <Peers>
            <Peer address="127.0.0.1"/>
          </Peers>
        </Discovery>
      </Domain>
    </CycloneDDS>
---
apiVersion: v1
kind: ConfigMap
metadata:
  name: perch-cyclonedds-worker
data:
  # perch-coordinator is the headless Service (coordinator-service.yaml): its DNS name
  # resolves to the coordinator pod's own IP, which is where discovery has to go.
  cyclonedds.xml: |
    <?xml version="1.0" encoding="UTF-8"?>
    <CycloneDDS xmlns="https://cdds.io/config">
      <Domain id="any">
        <General>
          <Interfaces>
            <NetworkInterface autodetermine="true"/>
          </Interfaces>
          <AllowMulticast>false</AllowMulticast>
        </General>
        <Discovery>
          <ParticipantIndex>auto</ParticipantIndex>
          <MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
          <Peers>
            <Peer address="perch-coordinator"/>
            <Peer address="127.0.0.1"/>
          </Peers>
        </Discovery>
      </Domain>
    </CycloneDDS>

# Tests of deploy/ (containers, Kubernetes, systemd): see tests/deploy/.

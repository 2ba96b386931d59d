# Tests of DDS Security (deploy/security/) with real processes.

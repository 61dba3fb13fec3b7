"""The rule-based privileged expert and the dataset recorder (import name ``pcsg_bench.expert``)."""

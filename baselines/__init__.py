"""The six HINT-Bench reference models, registered as ``hint_bench.models`` plugins."""

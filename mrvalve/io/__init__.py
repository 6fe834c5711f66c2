"""Files in and out: YAML configs with their line numbers, the one key-path grammar, atomic writes, CSV series."""

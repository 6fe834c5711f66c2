"""Files in and out: YAML configs with their line numbers, the one key-path grammar, the one atomic write and keyed
disk store (store.py), the one reader of measured CSV tables (csvtable.py), CSV series."""

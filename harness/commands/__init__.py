"""The command layer: the `harness` command line and the commands that draw pictures."""

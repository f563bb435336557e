# The host: pipeline parsing and validation, plugin loading, scheduling, run folders, the larmor command.

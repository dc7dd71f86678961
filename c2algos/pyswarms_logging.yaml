# A logging config that changes nothing (incremental, no handlers, no loggers): what
# c2algos/_pyswarms.py gives pyswarms' Reporter through LOG_CFG, in place of its default,
# which replaces the root logger's handlers and opens report.log in the working directory.
version: 1
incremental: true

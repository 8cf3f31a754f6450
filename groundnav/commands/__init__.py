"""`groundnav` subcommands, one module each (registered in `groundnav.cli.COMMAND_MODULES`)."""

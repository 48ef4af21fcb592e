"""The `wellclear` command line: the only code that knows flags, exit codes and stderr wording.

`harness.cli.main` holds the parser and the entry point; one module a subcommand.
"""

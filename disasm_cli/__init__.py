"""The `disasm` command line: runs the planning pipeline in-process; `serve`/`worker` start the service."""

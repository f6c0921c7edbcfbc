"""The ``ppc-flight`` subcommands, one module each: parse the options, turn them into the library's
typed settings, call the library, write and print the outputs.  Nothing below ``ppc_flight`` other
than this package knows about argparse.
"""

"""The thin command line: parse, build the config, call the library, turn MftoolError into one line."""

"""The command-line face of the library: parse arguments, call the API, format the output."""

"""Physics: one function per equation of docs/method.md, no files, no command line."""

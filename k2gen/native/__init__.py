"""The generated C on the host: compiler flags in one place, shared libraries, the cffi loader."""

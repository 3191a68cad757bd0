"""The ``piezocantilever`` command-line tool."""

"""The ``neurorl`` command line. Sub-command groups live in sibling modules (see ``main``)."""

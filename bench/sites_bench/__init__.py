"""The parts of bench/sites.py, one concept each: the lighting cases and the frames asked (``cases``),
the tallies against truth (``scoring``), the costs (``costs``) and the report (``report``). The
bench's entry point stays bench/sites.py."""

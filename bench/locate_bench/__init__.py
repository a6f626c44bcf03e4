"""The parts of bench/locate.py, one concept each: the scenes (``scenes``), the measurement and its
scoring (``measure``), and the report (``report``). The bench's entry point stays bench/locate.py."""

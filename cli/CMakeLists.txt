# The rangepose command-line program (being written).

"""The data sets of the flow models and Dynamics-Nets: their on-disk format and the
generators that render them."""

"""Dynamics-Nets and MPPI on the cart-pole (thesis 3.7): the transition models and
their training (pure torch), and the MPPI controller as a Drake system."""

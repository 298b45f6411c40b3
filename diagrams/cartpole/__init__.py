"""Drake's cart-pole with an RGB-D camera (thesis 3.7)."""

"""What every learned system shares: SE(3) math and the checkpoint format. Pure torch."""

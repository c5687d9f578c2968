"""A person in the loop: the live teleop session, its pacing, on-screen state and recordings."""

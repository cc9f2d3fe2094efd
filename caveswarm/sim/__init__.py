"""The world simulation: a SphereX team in a cave on an exact event-driven clock."""

"""Input devices for a person at the master: one protocol, the keyboard, SpaceMouse, gamepad, UDP bridge."""

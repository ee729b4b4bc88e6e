"""The MimicFunc stages (floor 3): each a function from typed inputs to typed outputs, plus a channel adapter."""

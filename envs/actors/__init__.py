"""Everything that moves or stands in the road: actor kinds, the ego, traffic, pedestrians,
scripted scenarios, and the contact geometry between their footprints."""

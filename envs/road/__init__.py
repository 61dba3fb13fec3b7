"""The road model: frames, lanes, towns (model, builder, registry), traffic signals and routes."""

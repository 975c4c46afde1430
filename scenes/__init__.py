"""Example shot files (see README.md here); `vfxmodal demo` renders demo.yaml."""

"""Built-in node types of vfxmodal (installed as ``vfxmodal.nodes``); one op per file."""

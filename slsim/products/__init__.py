"""The data contract between stages: pass names, the ``passes.exr`` /
``scene.json`` schema, dot truth, and the readers and writers that commit
an output set atomically. Every stage may import this room; it imports no
stage."""

"""bpy glue: read the character, render it in a temporary scene, write the results."""

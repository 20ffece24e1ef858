"""What a robot perceives: the lidars and the compiled ray casts they share with the
``closing`` substep rule. They read a world handed to them; the core builds it."""

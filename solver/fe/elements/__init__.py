"""Element formulations, one family a module (rods, bars, shear panels, shells with their membrane and
plate parts, springs, concentrated masses), whose stiffness and mass blocks the assembly adds up."""

//! Direct closed-loop simulation of plant and controller without FMI (being written).

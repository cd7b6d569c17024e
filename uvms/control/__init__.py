"""Control of a UVMS and of a team: tasks, references, task priority (eq. 10-25), cooperation
schemes (eq. 3-9), dynamic controllers (eq. 26-34 and a PID baseline) and allocation."""

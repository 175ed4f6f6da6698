"""How the arm moves: sampled trajectories and the timing law, the drive around a loop and the base's
periodic quadratures, closed workspace paths, and the tracking laws that follow them. The stages
(:mod:`pipeline.stages`) run these; nothing here records or reads a spec."""

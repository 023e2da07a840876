"""New faces (the paper's future work, Section 7): a person the codebook never saw, animated
by displacing the model's mean shape and appearance to theirs.
"""

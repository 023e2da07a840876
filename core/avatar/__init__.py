"""The 2.5D avatar (paper Section 6): a generic 3D face mesh driven by the shape model's
landmarks through radial basis functions (Eq. 6-7), textured with the synthesised appearance,
rendered with head pose.
"""

"""The 2.5D avatar (paper Section 6): a generic 3D face mesh driven by the shape model's
landmarks through radial basis functions (Eq. 6-7), textured with the synthesised appearance,
rendered with head pose.

mesh (the generic mesh) -> correspondence (landmark -> vertex, by hand) -> adapt (p(0), the
Eq. 7 deformer and texture coordinates for one talker) -> texture (appearance images as the
dynamic texture) -> camera, renderer (moderngl) -> animation (frames and videos) -> video
(utterances and tracked originals of a project, mp4s and stills) -> checks (the figures:
projection, PSNR against the 2D render, Eq. 7, the length scale).
"""
from core._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "mesh": ["FaceMesh", "MeshError", "load_obj", "load_mesh", "canonical_mesh", "symmetrise",
             "uv_mirror_index", "CANONICAL_MESH"],
    "correspondence": ["Correspondence", "CorrespondenceError", "load_correspondence",
                       "check_correspondence", "builtin_correspondence", "correspondence_for",
                       "draw_correspondence"],
    "deform": ["RBFDeformer", "phi", "PIGHIN_LENGTH"],
    "adapt": ["AdaptedMesh", "adapt_mesh", "model_scheme", "FADE_IN_PX", "FADE_OUT_PX"],
    "texture": ["DynamicTexture"],
    "camera": ["HeadPose", "Camera", "rotation_matrix", "pose_matrix"],
    "renderer": ["AvatarRenderer", "RendererError", "create_context", "vertex_normals"],
    "animation": ["Avatar", "AvatarError", "pose_path", "parse_key_poses", "read_pose_track",
                  "render_avatar_video", "POSE_COLUMNS"],
    "checks": ["zero_pose_check", "eq7_check", "scale_effect", "ZeroPoseCheck", "psnr",
               "draw_scale_plot"],
    "video": ["AvatarUtterance", "avatar_utterance", "tracked_utterance", "make_avatar_video",
              "write_stills"],
})

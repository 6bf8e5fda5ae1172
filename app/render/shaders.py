"""GLSL 3.30 core shaders: lit scene, shadow depth pass and the backdrop gradient.

The scene shader has one program for everything, switched by `u_mode`:
0 lit (Blinn-Phong), 1 unlit (aids, outlines), 2 eye (sclera, iris and pupil drawn about
the eye's local +x axis so they turn with the eye joints), 3 face (the head, with a smile
and cheeks about its local +x axis), 4 floor (soft tiles), 5 skin (the creature's skinned mesh:
vertex colours, and over the head a nose, rosy cheeks and a mouth whose curve and opening
come from `u_mouth`, all about the head's rest centre so the face has no seams).  Colours come in as sRGB and
are lit in linear space, tone mapped and written back as sRGB.
"""

SCENE_VS = """
#version 330
uniform mat4 u_model;
uniform mat4 u_view_proj;
in vec3 in_pos;
in vec3 in_normal;
in vec3 in_color;
in float in_tint;
out vec3 v_world;
out vec3 v_normal;
out vec3 v_local_n;
out vec3 v_color;
out float v_tint;
out float v_glow;
out float v_fog;
uniform vec3 u_cam_pos;
uniform vec2 u_fog_range;
void main() {
    vec4 w = u_model * vec4(in_pos, 1.0);
    v_fog = smoothstep(u_fog_range.x, u_fog_range.y, length(u_cam_pos - w.xyz));
    v_glow = 0.0;
    v_world = w.xyz;
    v_normal = mat3(u_model) * in_normal;
    v_local_n = in_normal;
    v_color = in_color;
    v_tint = in_tint;
    gl_Position = u_view_proj * w;
}
"""

SCENE_FS = """
#version 330
uniform vec3 u_color;
uniform float u_alpha;
uniform int u_mode;
uniform vec3 u_iris;
uniform vec3 u_cam_pos;
uniform vec3 u_light_dir;
uniform mat4 u_light_vp;
uniform sampler2DShadow u_shadow;
uniform float u_receive;
uniform float u_shadow_offset;
uniform float u_spec;
uniform float u_shininess;
uniform float u_rim;
uniform vec3 u_fog_color;
uniform vec2 u_fog_range;
uniform vec2 u_mouth;
uniform vec3 u_cream;
uniform vec3 u_belly;
uniform vec2 u_belly_radii;
in vec3 v_world;
in vec3 v_normal;
in vec3 v_local_n;
in vec3 v_color;
in float v_tint;
in float v_glow;
in float v_fog;
uniform vec3 u_glow_color;
out vec4 f_color;

vec3 lin(vec3 c) { return pow(max(c, vec3(0.0)), vec3(2.2)); }

float band(float x, float edge) {
    float w = fwidth(x) * 0.75 + 1e-5;
    return smoothstep(edge - w, edge + w, x);
}

float shadow_at(vec3 world, vec3 n) {
    vec4 lp = u_light_vp * vec4(world + n * u_shadow_offset, 1.0);
    vec3 p = lp.xyz / lp.w * 0.5 + 0.5;
    if (p.x <= 0.0 || p.x >= 1.0 || p.y <= 0.0 || p.y >= 1.0 || p.z >= 1.0) return 1.0;
    vec2 texel = 1.0 / vec2(textureSize(u_shadow, 0));
    // Four bilinear comparison taps: a soft 4x4 texel filter for the price of four lookups.
    float z = p.z - 0.0015;
#ifdef SHADOW_ONE_TAP
    // One bilinear comparison tap (a 2x2 texel filter): a software rasteriser's shadows.
    return texture(u_shadow, vec3(p.xy, z));
#endif
    float s = texture(u_shadow, vec3(p.xy + vec2(-0.75, -0.75) * texel, z))
            + texture(u_shadow, vec3(p.xy + vec2(0.75, -0.75) * texel, z))
            + texture(u_shadow, vec3(p.xy + vec2(-0.75, 0.75) * texel, z))
            + texture(u_shadow, vec3(p.xy + vec2(0.75, 0.75) * texel, z));
    return s * 0.25;
}

void main() {
    vec3 albedo = mix(u_color, v_color, v_tint);
    if (u_mode == 1) {
        f_color = vec4(albedo, u_alpha);
        return;
    }
    vec3 n = normalize(v_normal);
    if (!gl_FrontFacing) n = -n;
    float spec_k = u_spec;
    float glow = 0.0;
    if (u_mode == 2) {
        // Eye: the direction from its centre in the eye's own frame; +x is where it looks.
        vec3 d = normalize(v_local_n);
        float c = d.x;
        float iris = band(c, 0.80);
        float pupil = band(c, 0.935);
        float ring = band(c, 0.84);
        vec3 sclera = vec3(0.97, 0.96, 0.93);
        vec3 iris_col = mix(u_iris * 0.55, u_iris, ring);
        albedo = mix(sclera, iris_col, iris);
        albedo = mix(albedo, vec3(0.015), pupil);
        spec_k = 0.9;
    } else if (u_mode == 3) {
        // Head: a smile and two rosy cheeks below the eyes, about the head's +x axis.
        vec3 d = normalize(v_local_n);
        float front = band(d.x, 0.55);
        float y = d.y;
        float smile_z = -0.50 + 0.95 * y * y;
        float mouth = (1.0 - band(abs(d.z - smile_z), 0.035)) * (1.0 - band(abs(y), 0.30)) * front;
        float cheek_r = length(vec2((abs(y) - 0.56) / 1.2, d.z + 0.30));
        float cheek = (1.0 - smoothstep(0.08, 0.17, cheek_r)) * front;
        albedo = mix(albedo, vec3(0.98, 0.55, 0.48), cheek * 0.65);
        albedo = mix(albedo, vec3(0.38, 0.12, 0.10), mouth);
    } else if (u_mode == 5) {
#ifdef SKIN_DETAIL
        // Skin: the face about the head's rest centre (v_local_n), in directions from it.  Only the
        // skin's triangles near the face and the belly are drawn with SKIN_DETAIL defined (the
        // renderer splits the mesh): a software rasteriser runs both sides of a branch that differs
        // between pixels, so the rest of the body would pay for the face.  The edges' widths come
        // from derivatives taken here, outside the branches.
        float r = length(v_local_n);
        vec3 d = v_local_n / max(r, 1e-6);
        float y = d.y / 0.30;
        float fx = fwidth(d.x) * 0.75 + 1e-5, fy = fwidth(y) * 0.75 + 1e-5, fz = fwidth(d.z) * 0.75 + 1e-5;
        float mask = 0.0;
        if (r < 0.13) {
            float face = (1.0 - smoothstep(0.11, 0.13, r)) * smoothstep(0.45 - fx, 0.45 + fx, d.x);
            float yy = min(y * y, 1.0);
            float curve = u_mouth.x, open = u_mouth.y;
            float top = -0.50 + 0.11 * curve * (yy - 0.35);
            float bottom = top - 0.16 * open * (1.0 - yy);
            float t = 0.022;
            float across = 1.0 - smoothstep(1.0 - fy, 1.0 + fy, abs(y));
            float mouth = smoothstep(bottom - t - fz, bottom - t + fz, d.z)
                        * (1.0 - smoothstep(top + t - fz, top + t + fz, d.z)) * across * face;
            float inside = smoothstep(bottom - fz, bottom + fz, d.z) * (1.0 - smoothstep(top - fz, top + fz, d.z))
                         * across * face * step(0.02, open);
            float nr = length(vec2(d.y * 1.15, (d.z + 0.27) * 1.5));
            float nose = (1.0 - smoothstep(0.10 - 1.5 * fz, 0.10 + 1.5 * fz, nr)) * face;
            float cheek_r = length(vec2((abs(d.y) - 0.50) / 1.2, d.z + 0.33));
            float cheek = (1.0 - smoothstep(0.05, 0.15, cheek_r)) * face;
            // Cream: a face mask below the brow line (rest positions: no seams).
            mask = (1.0 - smoothstep(0.11, 0.13, r)) * smoothstep(0.40, 0.54, d.x - 0.8 * max(d.z - 0.02, 0.0))
                 * smoothstep(-0.80, -0.68, d.z);
            albedo = mix(albedo, u_cream, mask);
            albedo = mix(albedo, vec3(0.99, 0.58, 0.52), cheek * 0.55);
            albedo = mix(albedo, vec3(0.30, 0.11, 0.09), mouth);
            albedo = mix(albedo, vec3(0.55, 0.16, 0.16), inside);
            albedo = mix(albedo, vec3(0.22, 0.12, 0.10), nose);
            spec_k = mix(spec_k, 0.8, nose);
        }
        vec3 b = v_local_n - u_belly;
        if (b.x > -0.02) {
            // The cream belly: an oval on the trunk's front.
            float oval = length(vec2(b.y / u_belly_radii.x, b.z / u_belly_radii.y));
            albedo = mix(albedo, u_cream, smoothstep(-0.02, 0.0, b.x) * (1.0 - smoothstep(0.85, 1.0, oval)));
        }
#endif
    } else if (u_mode == 4) {
        // Floor: large soft tiles.
        vec2 cell = floor(v_world.xy / 0.5);
        float odd = mod(cell.x + cell.y, 2.0);
        albedo *= mix(1.0, 0.93, odd);
    }
    vec3 a = lin(albedo);
    vec3 L = normalize(u_light_dir);
    vec3 V = normalize(u_cam_pos - v_world);
    float ndl = max(dot(n, L), 0.0);
    float sh = 1.0;
    if (u_receive > 0.5 && ndl > 0.0) sh = shadow_at(v_world, n);
    vec3 key = vec3(1.0, 0.87, 0.70) * 2.3;
    vec3 F = normalize(vec3(0.7, -0.6, 0.25));
    vec3 fill = vec3(0.50, 0.60, 0.85) * 0.45;
    vec3 sky = vec3(0.62, 0.68, 0.80);
    vec3 ground = vec3(0.40, 0.32, 0.26);
    vec3 amb = mix(ground, sky, 0.5 + 0.5 * n.z) * 0.50;
    vec3 H = normalize(L + V);
    float spec = pow(max(dot(n, H), 0.0), u_shininess) * spec_k * ndl * sh;
    float rim = pow(1.0 - max(dot(n, V), 0.0), 3.0) * u_rim;
    vec3 c = a * (amb + key * ndl * sh + fill * max(dot(n, F), 0.0)) + key * spec
             + rim * vec3(1.0, 0.88, 0.72) * 0.5 + a * glow;
    c = vec3(1.0) - exp(-c * 1.1);
    c = pow(c, vec3(1.0 / 2.2));
    // A highlighted body part: tinted, brightest at its silhouette.
    float edge = pow(1.0 - max(dot(n, V), 0.0), 2.0);
    c = mix(c, u_glow_color, v_glow * (0.30 + 0.55 * edge));
    // Fog per vertex (meshes are small beside its 3 m ramp), per pixel on the floor's big triangles.
    float fog = v_fog;
    if (u_mode == 4) fog = smoothstep(u_fog_range.x, u_fog_range.y, length(u_cam_pos - v_world));
    f_color = vec4(mix(c, u_fog_color, fog), u_alpha);
}
"""

def with_defines(source: str, *names: str) -> str:
    """`source` with `#define NAME` lines after its #version line (shader variants)."""
    version, _, rest = source.lstrip("\n").partition("\n")
    return "\n".join([version, *(f"#define {name}" for name in names), rest])


SKIN_VS = """
#version 330
uniform mat4 u_bones[NBONES];
uniform mat4 u_view_proj;
uniform vec3 u_head_rest;
uniform int u_glow_bone;
in vec3 in_pos;
in vec3 in_normal;
in vec3 in_color;
in vec4 in_bones;
in vec4 in_weights;
out vec3 v_world;
out vec3 v_normal;
out vec3 v_local_n;
out vec3 v_color;
out float v_tint;
out float v_glow;
out float v_fog;
uniform vec3 u_cam_pos;
uniform vec2 u_fog_range;
void main() {
    // How much this vertex belongs to the highlighted body part (-1: none).
    v_glow = dot(in_weights, vec4(equal(ivec4(in_bones + 0.5), ivec4(u_glow_bone))));
    // Linear-blend skinning: each bone matrix is its link's pose now times its rest pose's inverse.
    mat4 m = u_bones[int(in_bones.x)] * in_weights.x + u_bones[int(in_bones.y)] * in_weights.y
           + u_bones[int(in_bones.z)] * in_weights.z + u_bones[int(in_bones.w)] * in_weights.w;
    vec4 w = m * vec4(in_pos, 1.0);
    v_fog = smoothstep(u_fog_range.x, u_fog_range.y, length(u_cam_pos - w.xyz));
    v_world = w.xyz;
    v_normal = mat3(m) * in_normal;
    v_local_n = in_pos - u_head_rest;
    v_color = in_color;
    v_tint = 1.0;
    gl_Position = u_view_proj * w;
}
"""

SKIN_DEPTH_VS = """
#version 330
uniform mat4 u_bones[NBONES];
uniform mat4 u_light_vp;
in vec3 in_pos;
in vec4 in_bones;
in vec4 in_weights;
void main() {
    mat4 m = u_bones[int(in_bones.x)] * in_weights.x + u_bones[int(in_bones.y)] * in_weights.y
           + u_bones[int(in_bones.z)] * in_weights.z + u_bones[int(in_bones.w)] * in_weights.w;
    gl_Position = u_light_vp * m * vec4(in_pos, 1.0);
}
"""

#: FXAA 3.11-style edge smoothing (luma from the tone-mapped image), for GLs without multisampling.
FXAA_VS = """
#version 330
out vec2 v_uv;
void main() {
    vec2 p = vec2(gl_VertexID == 1 ? 3.0 : -1.0, gl_VertexID == 2 ? 3.0 : -1.0);
    v_uv = p * 0.5 + 0.5;
    gl_Position = vec4(p, 0.0, 1.0);
}
"""

FXAA_FS = """
#version 330
uniform sampler2D u_tex;
in vec2 v_uv;
out vec4 f_color;
float luma(vec3 c) { return dot(c, vec3(0.299, 0.587, 0.114)); }
void main() {
    vec2 px = 1.0 / vec2(textureSize(u_tex, 0));
    // The pixel and its four diagonal neighbours lie on texel centres (the output has the input's
    // size): fetched without filtering, the same values for a quarter of a software sampler's work.
    ivec2 at = ivec2(gl_FragCoord.xy);
    ivec2 last = textureSize(u_tex, 0) - 1;
    vec3 m = texelFetch(u_tex, at, 0).rgb;
    float lm = luma(m);
    float nw = luma(texelFetch(u_tex, clamp(at + ivec2(-1, -1), ivec2(0), last), 0).rgb);
    float ne = luma(texelFetch(u_tex, clamp(at + ivec2(1, -1), ivec2(0), last), 0).rgb);
    float sw = luma(texelFetch(u_tex, clamp(at + ivec2(-1, 1), ivec2(0), last), 0).rgb);
    float se = luma(texelFetch(u_tex, clamp(at + ivec2(1, 1), ivec2(0), last), 0).rgb);
    float lo = min(lm, min(min(nw, ne), min(sw, se)));
    float hi = max(lm, max(max(nw, ne), max(sw, se)));
    if (hi - lo < max(0.0312, hi * 0.125)) { f_color = vec4(m, 1.0); return; }
    vec2 dir = vec2(-((nw + ne) - (sw + se)), (nw + sw) - (ne + se));
    float reduce = max((nw + ne + sw + se) * 0.25 * 0.125, 1.0 / 128.0);
    float rcp = 1.0 / (min(abs(dir.x), abs(dir.y)) + reduce);
    dir = clamp(dir * rcp, vec2(-8.0), vec2(8.0)) * px;
    vec3 a = 0.5 * (texture(u_tex, v_uv + dir * (1.0 / 3.0 - 0.5)).rgb
                  + texture(u_tex, v_uv + dir * (2.0 / 3.0 - 0.5)).rgb);
    vec3 b = a * 0.5 + 0.25 * (texture(u_tex, v_uv - dir * 0.5).rgb + texture(u_tex, v_uv + dir * 0.5).rgb);
    float lb = luma(b);
    f_color = vec4((lb < lo || lb > hi) ? a : b, 1.0);
}
"""

DEPTH_VS = """
#version 330
uniform mat4 u_model;
uniform mat4 u_light_vp;
in vec3 in_pos;
void main() {
    gl_Position = u_light_vp * u_model * vec4(in_pos, 1.0);
}
"""

DEPTH_FS = """
#version 330
void main() {
}
"""

BACKDROP_VS = """
#version 330
out float v_y;
void main() {
    vec2 p = vec2(gl_VertexID == 1 ? 3.0 : -1.0, gl_VertexID == 2 ? 3.0 : -1.0);
    v_y = p.y * 0.5 + 0.5;
    gl_Position = vec4(p, 0.999, 1.0);
}
"""

BACKDROP_FS = """
#version 330
uniform vec3 u_top;
uniform vec3 u_bottom;
in float v_y;
out vec4 f_color;
void main() {
    f_color = vec4(mix(u_bottom, u_top, smoothstep(0.0, 1.0, v_y)), 1.0);
}
"""

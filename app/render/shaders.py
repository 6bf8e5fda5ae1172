"""GLSL 3.30 core shaders: lit scene, shadow depth pass and the backdrop gradient.

The scene shader has one program for everything, switched by `u_mode`:
0 lit (Blinn-Phong), 1 unlit (aids, outlines), 2 eye (sclera, iris and pupil drawn about
the eye's local +x axis so they turn with the eye joints), 3 face (the head, with a smile
and cheeks about its local +x axis), 4 floor (soft tiles).  Colours come in as sRGB and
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
void main() {
    vec4 w = u_model * vec4(in_pos, 1.0);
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
uniform float u_spec;
uniform float u_shininess;
uniform float u_rim;
uniform vec3 u_fog_color;
uniform vec2 u_fog_range;
in vec3 v_world;
in vec3 v_normal;
in vec3 v_local_n;
in vec3 v_color;
in float v_tint;
out vec4 f_color;

vec3 lin(vec3 c) { return pow(max(c, vec3(0.0)), vec3(2.2)); }

float band(float x, float edge) {
    float w = fwidth(x) * 0.75 + 1e-5;
    return smoothstep(edge - w, edge + w, x);
}

float shadow_at(vec3 world, vec3 n) {
    vec4 lp = u_light_vp * vec4(world + n * 0.004, 1.0);
    vec3 p = lp.xyz / lp.w * 0.5 + 0.5;
    if (p.x <= 0.0 || p.x >= 1.0 || p.y <= 0.0 || p.y >= 1.0 || p.z >= 1.0) return 1.0;
    vec2 texel = 1.0 / vec2(textureSize(u_shadow, 0));
    // Four bilinear comparison taps: a soft 4x4 texel filter for the price of four lookups.
    float z = p.z - 0.0015;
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
    float fog = smoothstep(u_fog_range.x, u_fog_range.y, length(u_cam_pos - v_world));
    f_color = vec4(mix(c, u_fog_color, fog), u_alpha);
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

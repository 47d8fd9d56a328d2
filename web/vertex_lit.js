// A two-sided diffuse material lit per vertex: three.js's MeshLambertMaterial formula (the
// scene's ambient, hemisphere and directional lights; outgoing radiance = irradiance *
// BRDF_Lambert(diffuse) = irradiance * diffuse / pi, irradiance = ambient + hemisphere +
// sum max(n . l, 0) * light colour) evaluated at the vertices and interpolated (Gouraud), and
// the output colour-space conversion (linear to sRGB) also done per vertex.
//
// Why: without a GPU, Chromium runs WebGL on SwiftShader, where the fragment shader is the cost
// that grows with the pixels covered. Rendering the 32 x 32 cloth (930 x 760 view) back to back,
// per-fragment Lambert reaches about 55 frames a second and a fragment shader that only writes
// an interpolated colour well over twice that (web/tests/fps_probe.mjs, mesh-sync and
// mesh-vertexlit-sync). On a mesh whose cells are a few pixels wide, per-vertex and per-fragment
// diffuse light differ by the curvature within a cell; the side facing the camera is lit, as
// with DoubleSide, chosen per vertex instead of per fragment.
import * as THREE from 'three';

const vertexShader = /* glsl */ `
#include <common>
#include <lights_pars_begin>
uniform vec3 diffuse;
varying vec3 vColor;

vec3 linearToSRGB(const in vec3 c) {
  return mix(pow(c, vec3(0.41666)) * 1.055 - vec3(0.055), c * 12.92,
             vec3(lessThanEqual(c, vec3(0.0031308))));
}

void main() {
  vec4 mvPosition = modelViewMatrix * vec4(position, 1.0);
  gl_Position = projectionMatrix * mvPosition;
  vec3 n = normalize(normalMatrix * normal);
  // Two-sided: the normal of the side that faces the camera (view space: the eye at 0).
  if (dot(n, -mvPosition.xyz) < 0.0) n = -n;
  vec3 irradiance = getAmbientLightIrradiance(ambientLightColor);
#ifdef USE_LIGHT_PROBES
  irradiance += getLightProbeIrradiance(lightProbe, n);
#endif
#if NUM_HEMI_LIGHTS > 0
  for (int i = 0; i < NUM_HEMI_LIGHTS; i++) {
    irradiance += getHemisphereLightIrradiance(hemisphereLights[i], n);
  }
#endif
#if NUM_DIR_LIGHTS > 0
  for (int i = 0; i < NUM_DIR_LIGHTS; i++) {
    irradiance += saturate(dot(n, directionalLights[i].direction)) * directionalLights[i].color;
  }
#endif
  vColor = linearToSRGB(saturate(irradiance * BRDF_Lambert(diffuse)));
}
`;

const fragmentShader = /* glsl */ `
varying vec3 vColor;
void main() {
  gl_FragColor = vec4(vColor, 1.0);
}
`;

export function vertexLitMaterial(color) {
  return new THREE.ShaderMaterial({
    uniforms: THREE.UniformsUtils.merge([THREE.UniformsLib.lights,
      { diffuse: { value: new THREE.Color(color) } }]),
    vertexShader,
    fragmentShader,
    lights: true,
    side: THREE.DoubleSide,
  });
}

<?xml version="1.0" encoding="utf-8"?>
<!-- room-lights: a room lit by a point light, a spot light and a small area light; the TRUE reflectances and textures (the views are rendered from this file).
     Written by tools/datasets/make_datasets.py (edit that script, not this file). -->
<scene version="3.0.0">
    <default name="spp" value="100"/>
    <default name="res" value="256"/>
    <default name="max_depth" value="-1"/>

    <integrator type="path"><integer name="max_depth" value="$max_depth"/></integrator>

    <sensor type="perspective" id="view_corner_fl">
        <float name="fov" value="75"/>
        <transform name="to_world"><lookat origin="0.3, 1.7, 0.3" target="2.5, 0.6, 2" up="0, 1, 0"/></transform>
        <sampler type="multijitter"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_corner_fr">
        <float name="fov" value="75"/>
        <transform name="to_world"><lookat origin="4.7, 1.7, 0.3" target="2.5, 0.6, 2" up="0, 1, 0"/></transform>
        <sampler type="multijitter"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_corner_bl">
        <float name="fov" value="75"/>
        <transform name="to_world"><lookat origin="0.3, 1.7, 3.7" target="2.5, 0.6, 2" up="0, 1, 0"/></transform>
        <sampler type="multijitter"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_corner_br">
        <float name="fov" value="75"/>
        <transform name="to_world"><lookat origin="4.7, 1.7, 3.7" target="2.5, 0.6, 2" up="0, 1, 0"/></transform>
        <sampler type="multijitter"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_high_fl">
        <float name="fov" value="80"/>
        <transform name="to_world"><lookat origin="0.3, 2.6, 0.3" target="2.6, 0.3, 2.3" up="0, 1, 0"/></transform>
        <sampler type="multijitter"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_high_br">
        <float name="fov" value="80"/>
        <transform name="to_world"><lookat origin="4.7, 2.6, 3.7" target="2.3, 0.3, 1.6" up="0, 1, 0"/></transform>
        <sampler type="multijitter"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_low_front">
        <float name="fov" value="85"/>
        <transform name="to_world"><lookat origin="2.5, 0.3, 0.15" target="2.5, 0.6, 4" up="0, 1, 0"/></transform>
        <sampler type="multijitter"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_low_right">
        <float name="fov" value="75"/>
        <transform name="to_world"><lookat origin="4.85, 0.35, 2" target="1.6, 0.5, 2.6" up="0, 1, 0"/></transform>
        <sampler type="multijitter"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_sphere">
        <float name="fov" value="60"/>
        <transform name="to_world"><lookat origin="2.8, 1.2, 1.6" target="1.6, 0.5, 2.6" up="0, 1, 0"/></transform>
        <sampler type="multijitter"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_torus">
        <float name="fov" value="60"/>
        <transform name="to_world"><lookat origin="3.3, 1.3, 0.6" target="3.4, 0.15, 1.7" up="0, 1, 0"/></transform>
        <sampler type="multijitter"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_ceiling">
        <float name="fov" value="95"/>
        <transform name="to_world"><lookat origin="2.5, 0.9, 2" target="2.5, 2.8, 2.3" up="0, 1, 0"/></transform>
        <sampler type="multijitter"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_top">
        <float name="fov" value="100"/>
        <transform name="to_world"><lookat origin="2.5, 2.7, 2" target="2.5, 0, 2.01" up="0, 0, 1"/></transform>
        <sampler type="multijitter"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_cabinet_back">
        <float name="fov" value="70"/>
        <transform name="to_world"><lookat origin="1.1, 1.3, 3.4" target="0.3, 0.5, 1.9" up="0, 1, 0"/></transform>
        <sampler type="multijitter"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_cabinet_front">
        <float name="fov" value="75"/>
        <transform name="to_world"><lookat origin="0.9, 0.8, 0.1" target="0.25, 0.45, 0.9" up="0, 1, 0"/></transform>
        <sampler type="multijitter"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_cabinet_side">
        <float name="fov" value="60"/>
        <transform name="to_world"><lookat origin="1.9, 0.7, 0.35" target="0.3, 0.5, 0.95" up="0, 1, 0"/></transform>
        <sampler type="multijitter"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>

    <emitter type="point" id="point_light">
        <point name="position" value="2.6, 2.3, 1.6"/>
        <rgb name="intensity" value="9, 8.5, 7.5"/>
    </emitter>
    <emitter type="spot" id="spot_light">
        <transform name="to_world"><lookat origin="4.6, 2.6, 0.4" target="3.4, 0.15, 1.7" up="0, 1, 0"/></transform>
        <rgb name="intensity" value="30, 26, 20"/>
        <float name="cutoff_angle" value="25"/>
        <float name="beam_width" value="18"/>
    </emitter>

    <shape type="obj" id="floor">
        <string name="filename" value="meshes/floor.obj"/>
        <boolean name="face_normals" value="true"/>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/planks.png"/>
                <string name="wrap_mode" value="clamp"/>
            </texture>
        </bsdf>
    </shape>
    <shape type="obj" id="ceiling">
        <string name="filename" value="meshes/ceiling.obj"/>
        <boolean name="face_normals" value="true"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.8, 0.78"/></bsdf>
    </shape>
    <shape type="obj" id="back_wall">
        <string name="filename" value="meshes/back_wall.obj"/>
        <boolean name="face_normals" value="true"/>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/wall_gradient.png"/>
                <string name="wrap_mode" value="clamp"/>
            </texture>
        </bsdf>
    </shape>
    <shape type="obj" id="front_wall">
        <string name="filename" value="meshes/front_wall.obj"/>
        <boolean name="face_normals" value="true"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.72, 0.6"/></bsdf>
    </shape>
    <shape type="obj" id="left_wall">
        <string name="filename" value="meshes/left_wall.obj"/>
        <boolean name="face_normals" value="true"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.55, 0.65, 0.7"/></bsdf>
    </shape>
    <shape type="obj" id="right_wall">
        <string name="filename" value="meshes/right_wall.obj"/>
        <boolean name="face_normals" value="true"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.75, 0.6, 0.55"/></bsdf>
    </shape>
    <shape type="obj" id="cabinet">
        <string name="filename" value="meshes/cabinet.obj"/>
        <boolean name="face_normals" value="true"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.45, 0.3"/></bsdf>
    </shape>
    <shape type="obj" id="torus">
        <string name="filename" value="meshes/torus.obj"/>
        <boolean name="face_normals" value="true"/>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/torus_checker.png"/>
                <string name="wrap_mode" value="clamp"/>
            </texture>
        </bsdf>
    </shape>
    <shape type="sphere" id="sphere">
        <point name="center" value="1.6, 0.5, 2.6"/>
        <float name="radius" value="0.5"/>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/sphere_stripes.png"/>
                <string name="wrap_mode" value="clamp"/>
            </texture>
        </bsdf>
    </shape>
    <shape type="obj" id="area_light">
        <string name="filename" value="meshes/area_light.obj"/>
        <boolean name="face_normals" value="true"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0, 0, 0"/></bsdf>
        <emitter type="area"><rgb name="radiance" value="25, 24, 20"/></emitter>
    </shape>
</scene>

<?xml version="1.0" encoding="utf-8"?>
<!-- Cornell box: the published measurements and colours; written by make_scene.py
     (edit that script, not this file). Units about mm: x green wall (0) to red wall
     (556), y floor to ceiling (548.8), z open front (0) to back wall (559.2). -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="256"/>
    <default name="max_depth" value="-1"/>

    <integrator type="path"><integer name="max_depth" value="$max_depth"/></integrator>

    <sensor type="perspective" id="view_front">
        <float name="fov" value="80"/>
        <transform name="to_world"><lookat origin="278, 273, -1" target="278, 273, 559" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_top">
        <float name="fov" value="95"/>
        <transform name="to_world"><lookat origin="278, 535, 280" target="278, 0, 281" up="0, 0, 1"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_front_left">
        <float name="fov" value="80"/>
        <transform name="to_world"><lookat origin="540, 470, 15" target="230, 90, 390" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_front_right">
        <float name="fov" value="80"/>
        <transform name="to_world"><lookat origin="15, 470, 15" target="330, 90, 390" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_back_left">
        <float name="fov" value="80"/>
        <transform name="to_world"><lookat origin="540, 470, 545" target="230, 90, 150" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_back_right">
        <float name="fov" value="80"/>
        <transform name="to_world"><lookat origin="15, 470, 545" target="330, 90, 150" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_up">
        <float name="fov" value="85"/>
        <transform name="to_world"><lookat origin="278, 30, 15" target="278, 548, 420" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_low_back">
        <float name="fov" value="85"/>
        <transform name="to_world"><lookat origin="278, 45, 548" target="278, 90, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_side_left">
        <float name="fov" value="85"/>
        <transform name="to_world"><lookat origin="548, 280, 280" target="0, 200, 280" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_side_right">
        <float name="fov" value="85"/>
        <transform name="to_world"><lookat origin="8, 280, 280" target="556, 200, 280" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_left_low">
        <float name="fov" value="80"/>
        <transform name="to_world"><lookat origin="545, 60, 20" target="330, 150, 330" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_right_low">
        <float name="fov" value="80"/>
        <transform name="to_world"><lookat origin="12, 60, 20" target="250, 150, 300" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_back_left_low">
        <float name="fov" value="80"/>
        <transform name="to_world"><lookat origin="545, 60, 545" target="300, 150, 250" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>
    <sensor type="perspective" id="view_right_mid">
        <float name="fov" value="80"/>
        <transform name="to_world"><lookat origin="5, 250, 5" target="200, 60, 200" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
            <string name="pixel_format" value="rgb"/>
        </film>
    </sensor>

    <bsdf type="diffuse" id="bsdf_white"><rgb name="reflectance" value="0.73, 0.73, 0.73"/></bsdf>
    <bsdf type="diffuse" id="bsdf_red"><rgb name="reflectance" value="0.63, 0.065, 0.05"/></bsdf>
    <bsdf type="diffuse" id="bsdf_green"><rgb name="reflectance" value="0.14, 0.45, 0.091"/></bsdf>
    <bsdf type="diffuse" id="bsdf_light"><rgb name="reflectance" value="0.78, 0.78, 0.78"/></bsdf>

    <shape type="obj" id="floor">
        <string name="filename" value="meshes/floor.obj"/>
        <boolean name="face_normals" value="true"/>
        <ref id="bsdf_white"/>
    </shape>
    <shape type="obj" id="ceiling">
        <string name="filename" value="meshes/ceiling.obj"/>
        <boolean name="face_normals" value="true"/>
        <ref id="bsdf_white"/>
    </shape>
    <shape type="obj" id="back">
        <string name="filename" value="meshes/back.obj"/>
        <boolean name="face_normals" value="true"/>
        <ref id="bsdf_white"/>
    </shape>
    <shape type="obj" id="left_wall">
        <string name="filename" value="meshes/left_wall.obj"/>
        <boolean name="face_normals" value="true"/>
        <ref id="bsdf_red"/>
    </shape>
    <shape type="obj" id="right_wall">
        <string name="filename" value="meshes/right_wall.obj"/>
        <boolean name="face_normals" value="true"/>
        <ref id="bsdf_green"/>
    </shape>
    <shape type="obj" id="short_box">
        <string name="filename" value="meshes/short_box.obj"/>
        <boolean name="face_normals" value="true"/>
        <ref id="bsdf_white"/>
    </shape>
    <shape type="obj" id="tall_box">
        <string name="filename" value="meshes/tall_box.obj"/>
        <boolean name="face_normals" value="true"/>
        <ref id="bsdf_white"/>
    </shape>
    <shape type="obj" id="light">
        <string name="filename" value="meshes/light.obj"/>
        <boolean name="face_normals" value="true"/>
        <ref id="bsdf_light"/>
        <emitter type="area"><rgb name="radiance" value="18.387, 10.9873, 2.75357"/></emitter>
    </shape>
</scene>

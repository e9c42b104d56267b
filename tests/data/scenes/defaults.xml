<scene version="3.0.0">
    <default name="res" value="32"/>
    <default name="spp" value="8"/>
    <default name="name" value="cam"/>
    <sensor type="perspective" id="$name">
        <float name="fov" value="45"/>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="tent"/>
        </film>
    </sensor>
</scene>

<scene version="3.0.0">
    <sensor type="perspective">
        <film type="hdrfilm">
            <integer name="width" value="64"/>
            <integer name="height" value="64"/>
            <integer name="crop_offset_x" value="32"/>
            <integer name="crop_width" value="40"/>
        </film>
    </sensor>
</scene>

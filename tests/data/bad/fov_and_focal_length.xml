<scene version="3.0.0">
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <string name="focal_length" value="35mm"/>
    </sensor>
</scene>
